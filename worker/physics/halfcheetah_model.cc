// The gym/MuJoCo HalfCheetah (half_cheetah.xml): a torso capsule from x -0.5 to 0.5 with a
// head capsule, at height 0.7 on a planar root, a back leg (thigh, shin, foot) and a front
// leg, capsules of radius 0.046, friction 0.4, densities scaled to a total mass of 14 kg. Joints have MuJoCo's springs
// (stiffness) and dampers, armature 0.1, and gears 120/90/60 (back) and 120/60/30 (front).
#include <cmath>

#include "worker/physics/robot_model.h"

namespace qdfleet {

namespace {

// A MuJoCo capsule given by centre, axis-angle about y and half-length (its axis is the
// rotated z axis).
Geom y_capsule(Eigen::Vector3d centre, double angle, double half_length) {
  const Eigen::Vector3d dir(std::sin(angle), 0, std::cos(angle));
  return Geom::capsule(centre - half_length * dir, centre + half_length * dir, 0.046);
}

}  // namespace

RobotModel halfcheetah_model() {
  RobotModel m;
  m.name = "halfcheetah";
  m.root = RobotModel::Root::kPlanar;
  const Eigen::Vector3d torso(0, 0, 0.7);
  m.root_origin = torso;
  Body root;
  root.name = "torso";
  root.friction = 0.4;
  root.geoms.push_back(Geom::capsule(torso + Eigen::Vector3d(-0.5, 0, 0),
                                     torso + Eigen::Vector3d(0.5, 0, 0), 0.046));
  root.geoms.push_back(y_capsule(torso + Eigen::Vector3d(0.6, 0, 0.1), 0.87, 0.15));
  m.bodies.push_back(root);

  struct Part {
    const char* name;
    Eigen::Vector3d body_pos;  // relative to the parent body's origin
    Eigen::Vector3d geom_pos;  // relative to this body's origin
    double angle, half_length, lo, hi, stiffness, damping, gear;
  };
  const Part back[3] = {
      {"bthigh", {-0.5, 0, 0}, {0.1, 0, -0.13}, -3.8, 0.145, -0.52, 1.05, 240, 6, 120},
      {"bshin", {0.16, 0, -0.25}, {-0.14, 0, -0.07}, -2.03, 0.15, -0.785, 0.785, 180, 4.5, 90},
      {"bfoot", {-0.28, 0, -0.14}, {0.03, 0, -0.097}, -0.27, 0.094, -0.4, 0.785, 120, 3, 60},
  };
  const Part front[3] = {
      {"fthigh", {0.5, 0, 0}, {-0.07, 0, -0.12}, 0.52, 0.133, -1, 0.7, 180, 4.5, 120},
      {"fshin", {-0.14, 0, -0.24}, {0.065, 0, -0.09}, -0.6, 0.106, -1.2, 0.87, 120, 3, 60},
      {"ffoot", {0.13, 0, -0.18}, {0.045, 0, -0.07}, -0.6, 0.07, -0.5, 0.5, 60, 1.5, 30},
  };
  for (const Part* leg : {back, front}) {
    int parent = 0;
    Eigen::Vector3d origin = torso;
    for (int k = 0; k < 3; ++k) {
      const Part& p = leg[k];
      origin += p.body_pos;
      Body b;
      b.name = p.name;
      b.parent = parent;
      b.friction = 0.4;
      b.geoms.push_back(y_capsule(origin + p.geom_pos, p.angle, p.half_length));
      b.joint_anchor = origin;
      b.joint_axis = Eigen::Vector3d::UnitY();
      b.lower = p.lo;
      b.upper = p.hi;
      b.stiffness = p.stiffness;
      b.damping = p.damping;
      b.gear = p.gear;
      b.armature = 0.1;  // MuJoCo armature of every joint
      m.bodies.push_back(b);
      parent = static_cast<int>(m.bodies.size()) - 1;
    }
    m.feet.push_back(parent);
  }
  // half_cheetah.xml sets the total mass to 14 kg (settotalmass): scale the densities.
  const double scale = 14.0 / total_mass(m);
  for (Body& b : m.bodies) b.density *= scale;
  return m;
}

}  // namespace qdfleet
