#include "common/learning/policy_improvement.h"

#include <cstring>
#include <stdexcept>
#include <string>

#include "common/learning/adam.h"
#include "common/learning/td3_losses.h"
#include "common/rng.h"

namespace qdfleet {

namespace {
std::vector<int> layer_sizes(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> sizes{in};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(out);
  return sizes;
}
}  // namespace

nn::Mlp<float> policy_network(int obs_dim, const std::vector<int>& hidden, int action_dim) {
  return nn::Mlp<float>(layer_sizes(obs_dim, hidden, action_dim), nn::Output::kTanh);
}

nn::Mlp<float> critic_network(int obs_dim, int action_dim, const std::vector<int>& hidden) {
  return nn::Mlp<float>(layer_sizes(obs_dim + action_dim, hidden, 1), nn::Output::kLinear);
}

std::vector<int64_t> replay_slots(int n, uint64_t key, int64_t size) {
  std::vector<int64_t> slots(static_cast<size_t>(n));
  Rng rng(key);
  for (int64_t& s : slots) s = static_cast<int64_t>(rng.index(static_cast<uint64_t>(size)));
  return slots;
}

Eigen::VectorXf improve_policy(const PolicyImprovement& p, const Eigen::VectorXf& policy, uint64_t key) {
  const int np = p.policy_net->parameter_count();
  if (policy.size() != np)
    throw std::invalid_argument("policy gradient: policy of " + std::to_string(policy.size()) +
                                " parameters, the network has " + std::to_string(np));
  if (p.buffer_size < 1) throw std::invalid_argument("policy gradient: no transitions to learn from");
  const int obs_dim = p.policy_net->input_dim();
  Eigen::VectorXf x = policy;
  nn::Adam<float> adam(np, static_cast<float>(p.learning_rate));
  Eigen::VectorXf g(np);
  Eigen::MatrixXf obs(obs_dim, p.batch_size);
  for (int i = 0; i < p.steps; ++i) {
    const std::vector<int64_t> slots = replay_slots(p.batch_size, derive_key(key, static_cast<uint64_t>(i)), p.buffer_size);
    for (int j = 0; j < p.batch_size; ++j)
      std::memcpy(obs.col(j).data(), p.observation(slots[static_cast<size_t>(j)]), sizeof(float) * obs_dim);
    g.setZero();
    policy_loss(*p.policy_net, *p.critic_net, x.data(), p.critic, obs, g.data());
    adam.step(x.data(), g.data());
  }
  return x;
}

}  // namespace qdfleet
