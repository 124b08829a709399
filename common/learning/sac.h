// SAC (Haarnoja et al. 2018) with the automatic temperature, as PBT-ME's SAC agents use it
// (PBT-ME Table 7; QDax's SAC): a tanh-Gaussian policy (common/learning/sac_losses.h), twin critics
// with target networks, and the temperature alpha = exp(log_alpha) learnt towards a target
// entropy (-0.5 * action_dim unless set).
//
// One training step on a batch from the replay buffer takes three gradients at the state it
// starts from (QDax: the updates are simultaneous), then one Adam step each:
//   temperature: log_alpha on alpha * mean(-log pi(a~|s) - target_entropy), a~ ~ pi(s);
//   critics: y = reward_scaling * r + (1 - done) * discount *
//                (min(Q1', Q2')(s', a') - alpha * log pi(a'|s')),  a' ~ pi(s'),
//     on 0.5 * mean over the batch and both critics of (Q_c(s, a) - y)^2;
//   policy: on mean(alpha * log pi(a~|s) - min(Q1, Q2)(s, a~)) (fresh draws a~);
// then target <- tau * online + (1 - tau) * target for both critics.
// As in Td3, a truncated episode's last step bootstraps; a terminated one does not.
//
// Every draw comes from the step's key: training is a pure function of the buffer, the
// state and the keys.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "common/learning/adam.h"
#include "common/learning/mlp.h"
#include "common/learning/replay_buffer.h"

namespace qdfleet {

struct SacSettings {
  std::vector<int> policy_hidden = {256, 256};
  std::vector<int> critic_hidden = {256, 256};
  double policy_learning_rate = 3e-4;
  double critic_learning_rate = 3e-4;
  double alpha_learning_rate = 3e-4;
  double discount = 0.99;
  double reward_scaling = 1.0;
  double tau = 0.005;
  double initial_alpha = 1.0;
  // NaN: -0.5 * action_dim (QDax).
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  int batch_size = 256;
};

class Sac {
 public:
  using Vector = Eigen::VectorXf;

  // Networks initialised LeCun-uniform (biases 0) from stream `init_key`; the target critics
  // are copies. Throws std::invalid_argument on a batch size below 1 or a non-positive alpha.
  Sac(int obs_dim, int action_dim, SacSettings settings, uint64_t init_key);

  const SacSettings& settings() const { return settings_; }
  // obs -> 2 * action_dim (loc, raw scale), linear.
  const nn::Mlp<float>& policy_net() const { return policy_; }
  const nn::Mlp<float>& critic_net() const { return critic_; }
  int64_t steps() const { return steps_; }
  double alpha() const;
  double target_entropy() const { return target_entropy_; }

  void train_step(const ReplayBuffer& buffer, uint64_t key);

  // The policy's parameters: the genotype of a tanh-Gaussian policy (MlpPolicy's
  // kTanhGaussian head), whose deterministic action is tanh(loc).
  const Vector& policy() const { return policy_params_; }
  const Vector& critic1() const { return critic1_; }
  const Vector& critic2() const { return critic2_; }
  float log_alpha() const { return log_alpha_[0]; }
  // Takes over another agent's networks and temperature (PBT-ME's archive elites and
  // offspring): the targets become copies, the optimisers start afresh. Throws
  // std::invalid_argument on wrong sizes.
  void adopt(const Vector& policy, const Vector& critic1, const Vector& critic2, float log_alpha);

  std::string save() const;
  // Throws std::runtime_error on bytes of another shape.
  void load(const std::string& bytes);
  std::string digest() const;
  static uint64_t state_bytes(int obs_dim, int action_dim, const SacSettings& settings);

 private:
  int obs_dim_, action_dim_;
  SacSettings settings_;
  double target_entropy_;
  nn::Mlp<float> policy_, critic_;
  Vector policy_params_, critic1_, critic2_, target_critic1_, target_critic2_;
  Vector log_alpha_;  // one value, a vector for Adam
  nn::Adam<float> policy_adam_, critic1_adam_, critic2_adam_, alpha_adam_;
  int64_t steps_ = 0;
};

}  // namespace qdfleet
