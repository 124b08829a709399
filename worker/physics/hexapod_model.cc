// An 18-DoF hexapod in the spirit of Cully et al. (2015): a box body (0.40 x 0.24 x 0.06 m,
// 1.5 kg) with three legs per side; each leg a coxa (hinge about the vertical, 6 cm), a
// femur (hinge about the horizontal axis along the body, 8 cm) and a tibia (same axis,
// 12 cm pointing down at rest). Joint ranges: coxa +-22.5 deg, femur and tibia +-45 deg (the
// MEMES reference's); the joints are position-servoed.
#include "worker/physics/robot_model.h"

namespace qdfleet {

namespace {
constexpr double kQuarterPi = 3.14159265358979323846 / 4;
constexpr double kEighthPi = kQuarterPi / 2;
}

RobotModel hexapod_model() {
  RobotModel m;
  m.name = "hexapod";
  m.root = RobotModel::Root::kFree;
  const double body_z = 0.14;  // tibia tips 5 mm above the ground at rest
  Body root;
  root.name = "body";
  root.density = 1.5 / (0.40 * 0.24 * 0.06);
  root.geoms.push_back(Geom::box({0, 0, body_z}, {0.20, 0.12, 0.03}));
  m.bodies.push_back(root);
  const double xs[3] = {0.15, 0.0, -0.15};
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;  // +y (left) then -y (right)
    for (double x : xs) {
      const Eigen::Vector3d coxa_at(x, s * 0.12, body_z);
      const Eigen::Vector3d femur_at = coxa_at + Eigen::Vector3d(0, s * 0.06, 0);
      const Eigen::Vector3d tibia_at = femur_at + Eigen::Vector3d(0, s * 0.08, 0);
      auto add = [&](const char* name, int parent, Geom g, Eigen::Vector3d anchor,
                     Eigen::Vector3d axis, double range) {
        Body b;
        b.name = name;
        b.parent = parent;
        b.density = 1000;
        b.geoms.push_back(g);
        b.joint_anchor = anchor;
        b.joint_axis = axis;
        b.lower = -range;
        b.upper = range;
        m.bodies.push_back(b);
        return static_cast<int>(m.bodies.size()) - 1;
      };
      const int coxa = add("coxa", 0, Geom::capsule(coxa_at, femur_at, 0.02), coxa_at,
                           Eigen::Vector3d::UnitZ(), kEighthPi);
      const int femur = add("femur", coxa, Geom::capsule(femur_at, tibia_at, 0.02), femur_at,
                            Eigen::Vector3d(s, 0, 0), kQuarterPi);
      const int tibia = add("tibia", femur,
                            Geom::capsule(tibia_at, tibia_at - Eigen::Vector3d(0, 0, 0.12), 0.015),
                            tibia_at, Eigen::Vector3d(s, 0, 0), kQuarterPi);
      m.feet.push_back(tibia);
    }
  }
  return m;
}

}  // namespace qdfleet
