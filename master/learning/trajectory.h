// One evaluation's episode as the learners see it: the observations the policy saw, its
// actions and the rewards, T steps. Step t goes from obs.col(t) with actions.col(t) to
// obs.col(t + 1) and earns rewards[t]. The episode ended by termination (the robot left its
// healthy range: no value after the last step) or by truncation (the episode length: the
// last observation is a real state whose value the critic estimates).
#pragma once

#include <Eigen/Core>

namespace qdfleet {

struct Trajectory {
  Eigen::MatrixXf obs;      // obs_dim x (T + 1)
  Eigen::MatrixXf actions;  // action_dim x T
  Eigen::VectorXf rewards;  // T
  bool terminated = false;
  int steps() const { return static_cast<int>(rewards.size()); }
};

}  // namespace qdfleet
