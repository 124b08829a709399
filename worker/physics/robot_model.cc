#include "worker/physics/robot_model.h"

#include <cmath>

namespace qdfleet {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

Geom Geom::capsule(Eigen::Vector3d a, Eigen::Vector3d b, double r) {
  Geom g;
  g.type = Type::kCapsule;
  g.from = a;
  g.to = b;
  g.radius = r;
  return g;
}

Geom Geom::sphere(Eigen::Vector3d c, double r) {
  Geom g;
  g.type = Type::kSphere;
  g.from = g.to = c;
  g.radius = r;
  return g;
}

Geom Geom::box(Eigen::Vector3d c, Eigen::Vector3d half) {
  Geom g;
  g.type = Type::kBox;
  g.from = g.to = c;
  g.half_extents = half;
  return g;
}

double Geom::volume() const {
  const double r = radius;
  switch (type) {
    case Type::kCapsule:
      return kPi * r * r * length() + 4.0 / 3.0 * kPi * r * r * r;
    case Type::kSphere:
      return 4.0 / 3.0 * kPi * r * r * r;
    case Type::kBox:
      return 8.0 * half_extents.prod();
  }
  return 0;
}

namespace {

// Inertia of one geom about its own centre, world axes.
Eigen::Matrix3d geom_inertia(const Geom& g, double mass) {
  const double r = g.radius;
  switch (g.type) {
    case Geom::Type::kCapsule: {
      const double L = g.length();
      const double vc = kPi * r * r * L, vs = 4.0 / 3.0 * kPi * r * r * r;
      const double mc = mass * vc / (vc + vs), ms = mass - mc;
      const double axial = mc * r * r / 2 + ms * 2 * r * r / 5;
      const double perp = mc * (L * L / 12 + r * r / 4) +
                          ms * (2 * r * r / 5 + L * L / 4 + 3 * L * r / 8);
      Eigen::Vector3d u = L > 0 ? Eigen::Vector3d((g.to - g.from) / L) : Eigen::Vector3d::UnitZ();
      const Eigen::Matrix3d uu = u * u.transpose();
      return perp * (Eigen::Matrix3d::Identity() - uu) + axial * uu;
    }
    case Geom::Type::kSphere:
      return Eigen::Matrix3d::Identity() * (2.0 / 5.0 * mass * r * r);
    case Geom::Type::kBox: {
      const Eigen::Vector3d s = (2 * g.half_extents).array().square();
      return Eigen::Vector3d(s.y() + s.z(), s.x() + s.z(), s.x() + s.y()).asDiagonal() *
             (mass / 12.0);
    }
  }
  return Eigen::Matrix3d::Zero();
}

}  // namespace

MassProperties mass_properties(const Body& body) {
  MassProperties p;
  if (body.geoms.empty()) {  // light link
    p.mass = body.link_mass;
    p.com = body.joint_anchor;
    p.inertia = Eigen::Matrix3d::Identity() * body.link_inertia;
    return p;
  }
  for (const Geom& g : body.geoms) {
    const double m = body.density * g.volume();
    p.mass += m;
    p.com += m * 0.5 * (g.from + g.to);
  }
  if (p.mass <= 0) return p;
  p.com /= p.mass;
  for (const Geom& g : body.geoms) {
    const double m = body.density * g.volume();
    const Eigen::Vector3d c = 0.5 * (g.from + g.to) - p.com;
    p.inertia += geom_inertia(g, m) +
                 m * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
  }
  return p;
}

double total_mass(const RobotModel& model) {
  double m = 0;
  for (const Body& b : model.bodies) m += mass_properties(b).mass;
  return m;
}

}  // namespace qdfleet
