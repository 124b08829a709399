// What the master needs to know about a task: genotype and descriptor shapes and bounds,
// and the QD-score offset. Workers own the evaluation code (common/tasks/evaluator.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/tasks/trajectory_shape.h"
#include "proto/config.pb.h"

namespace qdfleet {

class Rng;  // common/rng.h

struct TaskSpec {
  std::string name;
  int genotype_dim = 0;
  Eigen::VectorXf genotype_lower;  // genotypes are clipped to [lower, upper] (+-inf: never)
  Eigen::VectorXf genotype_upper;
  Eigen::VectorXf init_lower;      // initial genotypes are uniform in [init_lower, init_upper]
  Eigen::VectorXf init_upper;
  int descriptor_dim = 0;
  Eigen::VectorXd descriptor_lower;
  Eigen::VectorXd descriptor_upper;
  double qd_offset = 0;  // makes every fitness non-negative in the QD score
  // The most control steps an episode runs (robot tasks; workers report each episode's
  // count, budget.max_environment_steps spends them); 0 for a task without episodes.
  int episode_length = 0;
  // A Markov decision process for the deep-RL learners (robot_task_is_mdp): the genotype
  // is an MLP policy obs_dim -> policy_hidden... -> action_dim (common/tasks/policy_mlp.h)
  // and an episode lasts at most episode_length steps; a state descriptor (one per step,
  // state_dim = descriptor_dim values) says where the robot is. All 0 / empty for other tasks.
  // tanh_gaussian: the policy has SAC's tanh-Gaussian head (2 * action_dim outputs).
  struct Mdp {
    int obs_dim = 0, action_dim = 0, episode_length = 0;
    std::vector<int> policy_hidden;
    int state_dim = 0;
    bool tanh_gaussian = false;
    TrajectoryShape shape() const { return {obs_dim, action_dim, state_dim}; }
  } mdp;
  bool is_mdp() const { return mdp.obs_dim > 0; }
};

// Builds the spec of config.name() from its row of the task table (task_table.h), or of
// the external task config declares (task.external: external_task.h), with
// config.qd_offset() when set. Throws ConfigError for an unknown task or bad parameters.
TaskSpec make_task_spec(const config::TaskConfig& config);

// `count` genotypes as the task initialises them (uniform in [init_lower, init_upper]),
// drawn from `rng` column by column.
Eigen::MatrixXf initial_genotypes(const TaskSpec& spec, int count, Rng& rng);

}  // namespace qdfleet
