// TD3 (Fujimoto et al. 2018) as PGA-ME uses it (Nilsson & Cully 2021; QDax's PGA-ME
// emitter): twin critics with target networks, a greedy actor with its target, and the
// policy-gradient variation of other policies against the first critic.
//
// One training step on a batch from the replay buffer:
//   a' = clip(pi'(s') + clip(policy_noise * N(0, 1), -noise_clip, noise_clip), -1, 1)
//   y  = reward_scaling * r + (1 - done) * discount * min(Q1'(s', a'), Q2'(s', a'))
//   critics: one Adam step on sum_c mean (Q_c(s, a) - y)^2
//   every policy_delay-th step (the first included): one Adam step of the greedy actor on
//   -mean Q1(s, pi(s)), then the soft updates  target <- tau * online + (1 - tau) * target
//   of both critics and the actor.
// A truncated episode's last step bootstraps from its real last observation (QDax masks
// such steps out because its environments reset in place; here the state is known).
//
// Every draw (batch indices, target noise) comes from the step's key, so training is a pure
// function of the buffer, the state and the keys.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/learning/adam.h"
#include "common/learning/mlp.h"
#include "common/learning/policy_improvement.h"
#include "common/learning/replay_buffer.h"

namespace qdfleet {

struct Td3Settings {
  std::vector<int> policy_hidden = {64, 64};
  std::vector<int> critic_hidden = {256, 256};
  double critic_learning_rate = 3e-4;
  double greedy_learning_rate = 3e-4;
  double discount = 0.99;
  double reward_scaling = 1.0;
  double tau = 0.005;
  double policy_noise = 0.2;
  double noise_clip = 0.5;
  int policy_delay = 2;
  int batch_size = 256;
};

class Td3 {
 public:
  using Vector = Eigen::VectorXf;

  // Networks initialised LeCun-uniform (biases 0) from stream `init_key`; targets are copies.
  Td3(int obs_dim, int action_dim, Td3Settings settings, uint64_t init_key);

  const Td3Settings& settings() const { return settings_; }
  const nn::Mlp<float>& policy_net() const { return policy_; }
  const nn::Mlp<float>& critic_net() const { return critic_; }
  // Training steps done so far.
  int64_t steps() const { return steps_; }

  // One training step (above) on a batch of settings().batch_size drawn by `key`. With
  // `relabel`, the batch's rewards are what it writes into them (QD-PG's diversity critic
  // learns from novelty rewards).
  using Relabel = std::function<void(TransitionBatch&)>;
  void train_step(const ReplayBuffer& buffer, uint64_t key, const Relabel& relabel = {});

  // `steps` Adam steps (learning rate `learning_rate`, fresh moments) of the policy with
  // parameters `policy` on -mean Q1(s, pi(s)), step i on a batch drawn by derive_key(key, i).
  // Reads the critic only: safe to call from several threads at once.
  // The same as a PolicyImprovement (common/learning/policy_improvement.h), which a worker runs on
  // its replica of the buffer's observations.
  Vector improve_policy(const Vector& policy, int steps, double learning_rate,
                        const ReplayBuffer& buffer, uint64_t key) const;
  PolicyImprovement policy_improvement(int steps, double learning_rate, const ReplayBuffer& buffer) const;

  const Vector& greedy_policy() const { return actor_; }
  // Takes over another agent's networks (PBT-ME's archive elites and offspring): the targets
  // become copies, the optimisers start afresh. Throws std::invalid_argument on wrong sizes.
  void adopt(const Vector& actor, const Vector& critic1, const Vector& critic2);
  const Vector& critic1() const { return critic1_; }
  const Vector& critic2() const { return critic2_; }

  // The whole state (networks, targets, optimiser moments, step count) as bytes, and back.
  // load() throws std::runtime_error on bytes of another shape.
  std::string save() const;
  void load(const std::string& bytes);
  // SHA-256 of save(), hex: equal digests mean equal learners.
  std::string digest() const;
  // Bytes of the state (networks, targets, moments).
  static uint64_t state_bytes(int obs_dim, int action_dim, const Td3Settings& settings);

 private:
  int obs_dim_, action_dim_;
  Td3Settings settings_;
  nn::Mlp<float> policy_, critic_;
  Vector actor_, target_actor_;
  Vector critic1_, critic2_, target_critic1_, target_critic2_;
  nn::Adam<float> actor_adam_, critic1_adam_, critic2_adam_;
  int64_t steps_ = 0;
};

// [obs; action] columns for a critic.
Eigen::MatrixXf critic_inputs(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& actions);

}  // namespace qdfleet
