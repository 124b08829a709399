// The gym/MuJoCo Walker2d (walker2d.xml, global coordinates): a torso capsule from z 1.45
// to 1.05 on a planar root (slide x, slide z, hinge y at height 1.25) and two identical
// legs of thigh (1.05 -> 0.6, r 0.05), leg (0.6 -> 0.1, r 0.04) and foot (x 0 -> 0.2 at
// z 0.1, r 0.06); hinges about -y; density 1000; gear 100; joint damping 0.1.
#include "worker/physics/robot_model.h"

namespace qdfleet {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}

RobotModel walker2d_model() {
  RobotModel m;
  m.name = "walker2d";
  m.root = RobotModel::Root::kPlanar;
  m.root_origin = Eigen::Vector3d(0, 0, 1.25);
  Body torso;
  torso.name = "torso";
  torso.friction = 0.9;
  torso.geoms.push_back(Geom::capsule({0, 0, 1.45}, {0, 0, 1.05}, 0.05));
  m.bodies.push_back(torso);
  for (int side = 0; side < 2; ++side) {
    const std::string suffix = side == 0 ? "" : "_left";
    auto add = [&](const std::string& name, int parent, Geom g, Eigen::Vector3d anchor,
                   double lo, double hi, double friction) {
      Body b;
      b.name = name + suffix;
      b.parent = parent;
      b.friction = friction;
      b.geoms.push_back(g);
      b.joint_anchor = anchor;
      b.joint_axis = Eigen::Vector3d(0, -1, 0);
      b.lower = lo * kDeg;
      b.upper = hi * kDeg;
      b.gear = 100;
      b.damping = 0.1;
      m.bodies.push_back(b);
      return static_cast<int>(m.bodies.size()) - 1;
    };
    const int thigh = add("thigh", 0, Geom::capsule({0, 0, 1.05}, {0, 0, 0.6}, 0.05), {0, 0, 1.05},
                          -150, 0, 0.9);
    const int leg =
        add("leg", thigh, Geom::capsule({0, 0, 0.6}, {0, 0, 0.1}, 0.04), {0, 0, 0.6}, -150, 0, 0.9);
    // gym gives the left foot friction 1.9, the right one 0.9.
    const int foot = add("foot", leg, Geom::capsule({0, 0, 0.1}, {0.2, 0, 0.1}, 0.06), {0, 0, 0.1},
                         -45, 45, side == 0 ? 0.9 : 1.9);
    m.feet.push_back(foot);
  }
  return m;
}

}  // namespace qdfleet
