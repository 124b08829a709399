// The gym/MuJoCo Humanoid (humanoid.xml), in world coordinates at the rest pose: torso
// (capsule, head sphere, upper waist) with its frame at z 1.4, lower waist, pelvis, two legs
// of thigh, shin and welded foot sphere, two arms of upper and lower arm (with the welded
// hand sphere); density 1000. MuJoCo puts two or three hinges into one body (abdomen z/y,
// hip x/z/y, shoulder 1/2); here each extra hinge gets a light link without geoms at the
// same anchor, in MuJoCo's joint order (the first listed hinge nearest the parent). The
// 0.004 rad pitch of the lower waist and pelvis frames (quat 1 0 -0.002 0) is left out.
//
// Joint order = action order (17): abdomen_z, abdomen_y, abdomen_x, right_hip_x,
// right_hip_z, right_hip_y, right_knee, left_hip_x, left_hip_z, left_hip_y, left_knee,
// right_shoulder1, right_shoulder2, right_elbow, left_shoulder1, left_shoulder2,
// left_elbow (gym lists abdomen_y before abdomen_z; the chain needs z first).
#include <cmath>

#include "worker/physics/robot_model.h"

namespace qdfleet {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Torque at action a in [-1, 1] = kGearScale * gym gear * a, i.e. gym's gear times its
// control range of +-0.4: abdomen and hip x/z 40 N m, hip y 120, knee 80, arms 10. The
// Humanoid's links are heavy enough (at rest a leg has 2.1 kg m^2 about the hip's x and y
// axes and 0.016 about its z axis, a lower arm 0.058 about its elbow) that MuJoCo's
// armature of 0.003-0.02 matters little, unlike the Ant's; it is added to the link
// inertias as for the HalfCheetah.
constexpr double kGearScale = 0.4;

// Light links between the hinges of one MuJoCo body: 10 g, 1e-5 kg m^2 each.
constexpr double kLightMass = 0.01;
constexpr double kLightInertia = 1e-5;

struct Hinge {
  const char* name;
  Eigen::Vector3d axis;
  double lo, hi;  // degrees
  double gear, stiffness, damping, armature;
};

}  // namespace

RobotModel humanoid_model() {
  using V = Eigen::Vector3d;
  RobotModel m;
  m.name = "humanoid";
  m.root = RobotModel::Root::kFree;

  // Adds the hinges of one MuJoCo body at `anchor`: light links for all but the last,
  // which carries the geoms. Returns the index of the last.
  auto add = [&](int parent, const std::string& body_name, const V& anchor,
                 std::initializer_list<Hinge> hinges, std::vector<Geom> geoms) {
    int index = parent;
    int k = 0;
    for (const Hinge& h : hinges) {
      const bool last = ++k == static_cast<int>(hinges.size());
      Body b;
      b.name = last ? body_name : body_name + "_" + h.name;
      b.parent = index;
      b.joint_anchor = anchor;
      b.joint_axis = h.axis.normalized();
      b.lower = h.lo * kDeg;
      b.upper = h.hi * kDeg;
      b.gear = kGearScale * h.gear;
      b.stiffness = h.stiffness;
      b.damping = h.damping;
      b.armature = h.armature;
      if (last) {
        b.geoms = geoms;
      } else {
        b.link_mass = kLightMass;
        b.link_inertia = kLightInertia;
      }
      m.bodies.push_back(b);
      index = static_cast<int>(m.bodies.size()) - 1;
    }
    return index;
  };

  Body torso;
  torso.name = "torso";
  torso.geoms = {Geom::capsule({0, -0.07, 1.4}, {0, 0.07, 1.4}, 0.07),
                 Geom::sphere({0, 0, 1.59}, 0.09),
                 Geom::capsule({-0.01, -0.06, 1.28}, {-0.01, 0.06, 1.28}, 0.06)};
  m.bodies.push_back(torso);

  // Lower waist at (-0.01, 0, 1.14), hinges 0.065 above; pelvis at z 0.975, hinge 0.1 above.
  const int lwaist = add(0, "lwaist", {-0.01, 0, 1.205},
                         {{"z", {0, 0, 1}, -45, 45, 100, 20, 5, 0.02},
                          {"y", {0, 1, 0}, -75, 30, 100, 10, 5, 0.02}},
                         {Geom::capsule({-0.01, -0.06, 1.14}, {-0.01, 0.06, 1.14}, 0.06)});
  const int pelvis = add(lwaist, "pelvis", {-0.01, 0, 1.075},
                         {{"x", {1, 0, 0}, -35, 35, 100, 10, 5, 0.02}},
                         {Geom::capsule({-0.03, -0.07, 0.975}, {-0.03, 0.07, 0.975}, 0.09)});

  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? -1 : 1;  // right leg at y -0.1, left at +0.1
    const std::string p = side == 0 ? "right_" : "left_";
    const V hip(-0.01, 0.1 * s, 0.935);
    // gym mirrors the left hip x and z axes with the same ranges; its left hip y reaches
    // -120 deg (the right one -110) and has armature 0.01 (the right one 0.008).
    const int thigh = add(pelvis, p + "thigh", hip,
                          {{"hip_x", {-s, 0, 0}, -25, 5, 100, 10, 5, 0.01},
                           {"hip_z", {0, 0, -s}, -60, 35, 100, 10, 5, 0.01},
                           {"hip_y", {0, 1, 0}, side == 0 ? -110.0 : -120.0, 20, 300, 20, 5,
                            side == 0 ? 0.008 : 0.01}},
                          {Geom::capsule(hip, hip + V(0, -0.01 * s, -0.34), 0.06)});
    // Shin at 0.403 below the hip, knee hinge 0.02 above it; the foot body (welded, no
    // joint) 0.45 below the shin with its sphere 0.1 above that. gym gives the left knee a
    // spring of 1, the right one none.
    const V shin(-0.01, 0.09 * s, 0.532);
    const int shin_index =
        add(thigh, p + "shin", shin + V(0, 0, 0.02),
            {{"knee", {0, -1, 0}, -160, -2, 200, side == 0 ? 0.0 : 1.0, 1, 0.006}},
            {Geom::capsule(shin, shin + V(0, 0, -0.3), 0.049),
             Geom::sphere(shin + V(0, 0, -0.45 + 0.1), 0.075)});
    m.feet.push_back(shin_index);
  }

  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? -1 : 1;  // right arm at y -0.17, left at +0.17
    const std::string p = side == 0 ? "right_" : "left_";
    const V shoulder(0, 0.17 * s, 1.46);
    const double lo = side == 0 ? -85 : -60, hi = side == 0 ? 60 : 85;
    const int upper = add(0, p + "upper_arm", shoulder,
                          {{"shoulder1", {2, -s, 1}, lo, hi, 25, 1, 1, 0.0068},
                           {"shoulder2", {0, s, 1}, lo, hi, 25, 1, 1, 0.0051}},
                          {Geom::capsule(shoulder, shoulder + V(0.16, 0.16 * s, -0.16), 0.04)});
    const V elbow = shoulder + V(0.18, 0.18 * s, -0.18);
    add(upper, p + "lower_arm", elbow,
        {{"elbow", {0, -1, side == 0 ? 1.0 : -1.0}, -90, 50, 25, 0, 1, 0.0028}},
        {Geom::capsule(elbow + V(0.01, -0.01 * s, 0.01), elbow + V(0.17, -0.17 * s, 0.17), 0.031),
         Geom::sphere(elbow + V(0.18, -0.18 * s, 0.18), 0.04)});
  }
  return m;
}

}  // namespace qdfleet
