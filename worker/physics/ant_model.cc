// The gym/MuJoCo Ant (ant.xml): a sphere torso of radius 0.25 at height 0.75 with four
// legs along the diagonals, each a hip (vertical axis, +-30 deg) and an ankle (30..70 deg
// downwards), capsules of radius 0.08, density 5. The short "aux" capsules between torso
// and hips are welded to the torso, as in MuJoCo.
#include <cmath>

#include "worker/physics/robot_model.h"

namespace qdfleet {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
// ant.xml's actuation: gear 150, and on every hinge armature 1 and damping 1. The armature
// (rotor inertia, 200 times a leg's own ~0.005 kg m^2) is what makes gear 150 usable; it
// lives in joint space (the episode's armature servos, episode.h), not in the links.
constexpr double kAntGear = 150.0;
constexpr double kAntArmature = 1.0;
constexpr double kAntDamping = 1.0;
}

RobotModel ant_model() {
  RobotModel m;
  m.name = "ant";
  m.root = RobotModel::Root::kFree;
  const Eigen::Vector3d torso(0, 0, 0.75);
  const double r = 0.08;

  Body root;
  root.name = "torso";
  root.density = 5.0;
  root.geoms.push_back(Geom::sphere(torso, 0.25));
  // Legs in MuJoCo's body order: front left, front right, back left, back right. Each:
  // planar direction (unit diagonal), ankle axis, ankle range.
  struct Leg {
    double dx, dy;
    Eigen::Vector3d ankle_axis;
    double lo, hi;
  };
  const Leg legs[4] = {
      {1, 1, {-1, 1, 0}, 30, 70},
      {-1, 1, {1, 1, 0}, -70, -30},
      {-1, -1, {-1, 1, 0}, -70, -30},
      {1, -1, {1, 1, 0}, 30, 70},
  };
  for (const Leg& leg : legs)
    root.geoms.push_back(Geom::capsule(torso, torso + Eigen::Vector3d(0.2 * leg.dx, 0.2 * leg.dy, 0), r));
  m.bodies.push_back(root);

  for (int i = 0; i < 4; ++i) {
    const Leg& leg = legs[i];
    const Eigen::Vector3d d(leg.dx, leg.dy, 0);
    const Eigen::Vector3d hip_at = torso + 0.2 * d, ankle_at = torso + 0.4 * d;
    Body hip;
    hip.name = "hip_" + std::to_string(i + 1);
    hip.parent = 0;
    hip.density = 5.0;
    hip.geoms.push_back(Geom::capsule(hip_at, ankle_at, r));
    hip.joint_anchor = hip_at;
    hip.joint_axis = Eigen::Vector3d::UnitZ();
    hip.gear = kAntGear;
    hip.armature = kAntArmature;
    hip.damping = kAntDamping;
    hip.lower = -30 * kDeg;
    hip.upper = 30 * kDeg;
    const int hip_index = static_cast<int>(m.bodies.size());
    m.bodies.push_back(hip);

    Body ankle;
    ankle.name = "ankle_" + std::to_string(i + 1);
    ankle.parent = hip_index;
    ankle.density = 5.0;
    ankle.geoms.push_back(Geom::capsule(ankle_at, torso + 0.8 * d, r));
    ankle.joint_anchor = ankle_at;
    ankle.joint_axis = leg.ankle_axis.normalized();
    ankle.gear = kAntGear;
    ankle.armature = kAntArmature;
    ankle.damping = kAntDamping;
    ankle.lower = leg.lo * kDeg;
    ankle.upper = leg.hi * kDeg;
    m.feet.push_back(static_cast<int>(m.bodies.size()));
    m.bodies.push_back(ankle);
  }
  return m;
}

}  // namespace qdfleet
