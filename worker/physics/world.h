// One Bullet world holding one robot (a btMultiBody built from a RobotModel), a ground
// plane and optional static capsules. Built once per evaluator (one per worker thread) and
// reset between episodes: reset() restores the state of a freshly built world, so an
// episode depends only on its initial joint state and actions, never on earlier episodes.
//
// Bullet settings: double precision (the -float64 libraries), btSimpleBroadphase (its pair
// order depends only on the current poses), split impulse off (btMultiBody joint limits
// misbehave with it), no sleeping, no self-collision (as in the gym models).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "worker/physics/robot_model.h"

class btMultiBody;

namespace qdfleet {

struct WorldOptions {
  double dt = 0.01;  // physics step, seconds
  // Static capsules: end points and radius.
  struct Capsule {
    Eigen::Vector3d a, b;
    double radius;
  };
  std::vector<Capsule> obstacles;
  // Position servos (btMultiBodyJointMotor) on every joint instead of torque control.
  bool position_servos = false;
  double servo_max_torque = 4.0;  // N m
  double servo_gain = 0.3;        // Bullet's position gain (fraction of the error per step)
  // Armature in joint space (MuJoCo's rotor inertia, which btMultiBody lacks): every joint
  // is driven by a velocity motor of at most its gear in torque, towards the velocity its
  // MuJoCo equation gives (RobotEpisode computes it), and armature is not added to the
  // links' inertia.
  bool armature_servos = false;
  double contact_distance = 0.005;  // a foot touches the ground below this distance, m
  // Bullet clamps joint speeds at max_coordinate_speed, which hides blow-ups; a joint
  // faster than max_joint_speed (well below the clamp) marks the episode as blown up.
  double max_coordinate_speed = 1000;  // rad/s
  double max_joint_speed = 300;        // rad/s
  double max_root_speed = 50;          // m/s
  double max_root_spin = 100;          // rad/s
};

class PhysicsWorld {
 public:
  PhysicsWorld(RobotModel model, WorldOptions options);
  ~PhysicsWorld();
  PhysicsWorld(const PhysicsWorld&) = delete;
  PhysicsWorld& operator=(const PhysicsWorld&) = delete;

  const RobotModel& model() const { return model_; }
  int num_joints() const { return model_.num_joints(); }
  double dt() const { return options_.dt; }

  // Puts the robot at its rest pose with the given joint positions and velocities (nullptr:
  // zero), root at rest and still, and clears contacts, pair cache and solver state.
  // Positions are clamped into the joint ranges.
  void reset(const double* q = nullptr, const double* qd = nullptr);
  // Joint torques for the next step (torque control).
  void set_torques(const double* tau);
  // Joint position targets for the next step (servo control).
  void set_position_targets(const double* q);
  // Joint velocity targets for the next step (armature servos).
  void set_velocity_targets(const double* qd);
  // One physics step of dt seconds.
  void step();

  double joint_pos(int j) const;
  double joint_vel(int j) const;
  // Root (torso) state. Free root: COM; planar root: the pivot. World frame.
  Eigen::Vector3d root_position() const;
  // The robot's centre of mass, world frame.
  Eigen::Vector3d com_position() const;
  Eigen::Vector4d root_quaternion() const;  // (w, x, y, z), root body frame to world
  Eigen::Vector3d root_velocity() const;
  Eigen::Vector3d root_angular_velocity() const;
  // Planar root coordinates: 0 = x, 1 = z (from rest), 2 = pitch; and their rates.
  double planar_q(int k) const;
  double planar_qd(int k) const;

  // contact[i] = 1 if foot model().feet[i] is within contact_distance of the ground.
  void foot_contacts(uint8_t* contact) const;
  // False if the state is not finite or absurd (speeds no physical rollout reaches, a
  // joint at Bullet's speed clamp): the episode blew up.
  bool sane() const;

  btMultiBody* multibody();  // for tests that push the robot around

 private:
  struct Impl;
  RobotModel model_;
  WorldOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qdfleet
