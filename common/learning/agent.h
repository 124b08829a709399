// An RL agent of PBT and PBT-ME (Pierrot & Flajolet, Sec. 3): (theta, phi, h), a policy,
// the other learnt parameters (twin critics with their targets, SAC's temperature, the
// optimisers' moments), hyperparameters, and the agent's own replay buffer. SAC (Table 7) or
// TD3 (Table 8) agents; the policy's parameters are the task's genotype (SAC's with the
// tanh-Gaussian head).
//
// An agent is a value: copying it copies everything, buffer included (PBT's copies of the
// best agents).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/learning/replay_buffer.h"
#include "common/learning/sac.h"
#include "common/learning/td3.h"

namespace qdfleet {

class Rng;

enum class AgentKind { kSac, kTd3 };

// The hyperparameters an agent draws (a kind uses its own: SAC alpha_learning_rate and
// reward_scaling; TD3 policy_noise, noise_clip, exploration_noise).
struct AgentHyperparameters {
  double discount = 0.99;
  double policy_learning_rate = 3e-4;
  double critic_learning_rate = 3e-4;
  double alpha_learning_rate = 3e-4;
  double reward_scaling = 1;
  double policy_noise = 0.2;
  double noise_clip = 0.5;
  double exploration_noise = 0.1;

  static constexpr int kCount = 8;
  std::vector<double> values() const;
  // Throws std::invalid_argument on another count.
  static AgentHyperparameters from_values(const std::vector<double>& values);
};

// [low, high] of each hyperparameter; draw() is uniform in each (a fixed value: low = high).
struct HyperparameterRanges {
  using Range = std::pair<double, double>;
  Range discount{0.9, 1.0}, policy_learning_rate{3e-5, 3e-3}, critic_learning_rate{3e-5, 3e-3},
      alpha_learning_rate{3e-5, 3e-3}, reward_scaling{0.1, 10}, policy_noise{0, 1}, noise_clip{0, 1},
      exploration_noise{0, 0.2};
  // The paper's ranges for the kind (TD3: reward scaling 1, Table 8 has none).
  static HyperparameterRanges paper(AgentKind kind);
  AgentHyperparameters draw(Rng& rng) const;
};

struct AgentShape {
  AgentKind kind = AgentKind::kSac;
  int obs_dim = 0, action_dim = 0, state_dim = 0;
  std::vector<int> policy_hidden, critic_hidden;
  int batch_size = 256;
  double tau = 0.005;
  int64_t buffer_capacity = 100000;
};

// What an archive elite keeps of an agent besides its policy (the elite's genotype): the
// critics, SAC's log temperature, and the hyperparameters. Optimiser moments and targets are
// not kept (QDax keeps them out of its repertoire too); an agent adopting an elite starts them
// afresh.
struct AgentGenes {
  Eigen::VectorXf learnables;  // critic1, critic2 (, log_alpha)
  AgentHyperparameters hyperparameters;
};

class Agent {
 public:
  // Networks initialised from `init_key`; an empty buffer. Throws std::invalid_argument on
  // an impossible shape.
  Agent(const AgentShape& shape, const AgentHyperparameters& hyperparameters, uint64_t init_key);

  AgentKind kind() const { return shape_.kind; }
  const AgentHyperparameters& hyperparameters() const { return hyperparameters_; }
  // The policy's parameters: the genotype the workers evaluate.
  const Eigen::VectorXf& policy() const;
  // The noise scale of its exploring episodes: TD3's exploration noise; 1 for SAC (its own
  // scale).
  float exploration() const;
  AgentGenes genes() const;
  // The elite's policy and genes in place of its own; its buffer stays. Throws
  // std::invalid_argument on sizes of another shape.
  void adopt(const Eigen::VectorXf& policy, const AgentGenes& genes);
  // New hyperparameters, every learnt value kept (optimiser moments included).
  void set_hyperparameters(const AgentHyperparameters& hyperparameters);
  // Training steps first_step .. first_step + steps - 1 on its buffer, step i keyed
  // derive_key(key, i) (so a run of steps may be split anywhere); none while the buffer is
  // empty.
  void train(int first_step, int steps, uint64_t key);
  ReplayBuffer& buffer() { return buffer_; }
  const ReplayBuffer& buffer() const { return buffer_; }

  // The learner's state (networks, targets, moments) as bytes, and back; the buffer saves on
  // its own. load_learner throws std::runtime_error on another shape.
  std::string save_learner() const;
  void load_learner(const std::string& bytes);
  // SHA-256 of the learner's state and the buffer, hex.
  std::string digest() const;

  // Floats of AgentGenes::learnables, and bytes of one agent's state with a full buffer.
  static int64_t learnables_size(const AgentShape& shape);
  static uint64_t state_bytes(const AgentShape& shape);

 private:
  SacSettings sac_settings() const;
  Td3Settings td3_settings() const;

  AgentShape shape_;
  AgentHyperparameters hyperparameters_;
  std::optional<Sac> sac_;
  std::optional<Td3> td3_;
  ReplayBuffer buffer_;
};

}  // namespace qdfleet
