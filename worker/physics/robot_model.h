// A robot described as data, the way MuJoCo model files describe the gym robots: rigid
// bodies made of capsules, spheres and boxes given in world coordinates at the rest pose,
// each attached to its parent by one hinge. PhysicsWorld turns it into a btMultiBody.
// MuJoCo bodies with several hinges (the Humanoid's hips, abdomen and shoulders) become
// chains of light links without geoms, one hinge each, all at the same anchor.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace qdfleet {

struct Geom {
  enum class Type { kCapsule, kSphere, kBox };
  Type type = Type::kCapsule;
  Eigen::Vector3d from = Eigen::Vector3d::Zero();  // capsule axis end points; sphere and
  Eigen::Vector3d to = Eigen::Vector3d::Zero();    // box centre = from
  double radius = 0;
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // box, axis-aligned at rest

  static Geom capsule(Eigen::Vector3d a, Eigen::Vector3d b, double r);
  static Geom sphere(Eigen::Vector3d c, double r);
  static Geom box(Eigen::Vector3d c, Eigen::Vector3d half);
  double volume() const;
  double length() const { return (to - from).norm(); }  // capsule cylinder length
};

struct Body {
  std::string name;
  int parent = -1;  // index of the parent body; -1 for the root (body 0)
  std::vector<Geom> geoms;
  double density = 1000;  // kg/m^3, MuJoCo's default; mass = density * volume
  double friction = 1.0;
  // The hinge to the parent (unused for the root), world frame at the rest pose.
  Eigen::Vector3d joint_anchor = Eigen::Vector3d::Zero();
  Eigen::Vector3d joint_axis = Eigen::Vector3d::UnitZ();
  double lower = 0, upper = 0;  // joint range, radians
  double gear = 1;              // torque = gear * action
  double stiffness = 0;         // spring torque -stiffness * q
  double damping = 0;           // viscous torque -damping * qdot
  double armature = 0;          // extra inertia about the joint axis, kg m^2
  // A body without geoms is a light link between two hinges of one MuJoCo body: a point
  // mass at the joint anchor with this mass and isotropic inertia, and no collider.
  double link_mass = 0;     // kg
  double link_inertia = 0;  // kg m^2
};

struct MassProperties {
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the COM, world axes
};

struct RobotModel {
  std::string name;
  // kFree: the root body floats (6 DoF). kPlanar: the root moves in the x-z plane (slide
  // x, slide z, hinge about y at root_origin), as MuJoCo's rootx/rootz/rooty joints.
  enum class Root { kFree, kPlanar };
  Root root = Root::kFree;
  Eigen::Vector3d root_origin = Eigen::Vector3d::Zero();  // planar pivot at rest
  std::vector<Body> bodies;  // parents before children; every body but the root has a hinge
  std::vector<int> feet;     // bodies whose ground contact the descriptors count
  int num_joints() const { return static_cast<int>(bodies.size()) - 1; }
};

// Mass, centre of mass and inertia of a body from its geoms (uniform density; capsules as
// a cylinder plus two hemispheres, as MuJoCo computes them).
MassProperties mass_properties(const Body& body);
// Total mass of the robot.
double total_mass(const RobotModel& model);

// The models (gym/MuJoCo geometry and masses; Hexapod after Cully et al. 2015).
RobotModel ant_model();
RobotModel walker2d_model();
RobotModel halfcheetah_model();
RobotModel hexapod_model();
RobotModel humanoid_model();

}  // namespace qdfleet
