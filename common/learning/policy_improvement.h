// The policy-gradient variation of PGA-ME and QD-PG, as one pure function that the master
// (on its replay buffer) and a worker (on its replica of the buffer's observations,
// worker/learner_replica.h) both call, so a child is bit for bit the same wherever it was
// computed:
//   `steps` Adam steps (fresh moments) of the policy on -mean Q1(s, pi(s)) (td3_losses.h),
//   step i on the observations of the slots replay_slots(batch_size, derive_key(key, i), size).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "common/learning/mlp.h"

namespace qdfleet {

// TD3's networks for a task: the policy obs -> hidden... -> actions (tanh) and a critic
// [obs; action] -> hidden... -> Q (linear). The master's learners and the workers build them
// alike.
nn::Mlp<float> policy_network(int obs_dim, const std::vector<int>& hidden, int action_dim);
nn::Mlp<float> critic_network(int obs_dim, int action_dim, const std::vector<int>& hidden);

// The ring slots of a uniform draw with replacement of n transitions from a replay buffer of
// `size` transitions, by stream `key`: the replay buffer's sample() and its replicas use it.
std::vector<int64_t> replay_slots(int n, uint64_t key, int64_t size);

struct PolicyImprovement {
  const nn::Mlp<float>* policy_net;  // obs -> action (tanh)
  const nn::Mlp<float>* critic_net;  // [obs; action] -> Q
  const float* critic;               // Q1's parameters
  int steps = 0;
  double learning_rate = 0;
  int batch_size = 0;
  int64_t buffer_size = 0;           // transitions held (the slots drawn are below it)
  // The observation (obs_dim floats) held in a ring slot.
  std::function<const float*(int64_t slot)> observation;
};

// The improved policy; throws std::invalid_argument on a policy of the wrong size or an
// empty buffer.
Eigen::VectorXf improve_policy(const PolicyImprovement& p, const Eigen::VectorXf& policy, uint64_t key);

}  // namespace qdfleet
