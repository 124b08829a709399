// One evaluation's episode as the learners see it: the observations the policy saw, its
// actions, the rewards and the state descriptors of the observed states, T steps. Step t goes from obs.col(t) with actions.col(t) to
// obs.col(t + 1) and earns rewards[t]. The episode ended by termination (the robot left its
// healthy range: no value after the last step) or by truncation (the episode length: the
// last observation is a real state whose value the critic estimates).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/tasks/trajectory_shape.h"

namespace qdfleet {

struct Trajectory {
  Eigen::MatrixXf obs;      // obs_dim x (T + 1)
  Eigen::MatrixXf actions;  // action_dim x T
  Eigen::VectorXf rewards;  // T
  Eigen::MatrixXf states;   // state_dim x (T + 1): state descriptor of obs.col(t)
  bool terminated = false;
  int steps() const { return static_cast<int>(rewards.size()); }
};

// Splits a stream of rows of shape.row_width() floats (the wire layout of
// proto/lcm/trajectory_chunk_t.lcm: per candidate with steps[i] > 0, its steps' rows, then a
// row with its last observation) into one trajectory per candidate (none for steps 0). The
// stream must hold exactly those rows.
std::vector<Trajectory> split_trajectories(const std::vector<float>& rows, const TrajectoryShape& shape,
                                           const std::vector<int32_t>& steps,
                                           const std::vector<uint8_t>& terminated);

}  // namespace qdfleet
