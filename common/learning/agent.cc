#include "common/learning/agent.h"

#include <stdexcept>

#include "common/rng.h"
#include "common/sha256.h"
#include "common/learning/policy_improvement.h"

namespace qdfleet {

std::vector<double> AgentHyperparameters::values() const {
  return {discount,       policy_learning_rate, critic_learning_rate, alpha_learning_rate,
          reward_scaling, policy_noise,         noise_clip,           exploration_noise};
}

AgentHyperparameters AgentHyperparameters::from_values(const std::vector<double>& v) {
  if (v.size() != kCount) throw std::invalid_argument("agent hyperparameters: expected 8 values");
  AgentHyperparameters h;
  h.discount = v[0];
  h.policy_learning_rate = v[1];
  h.critic_learning_rate = v[2];
  h.alpha_learning_rate = v[3];
  h.reward_scaling = v[4];
  h.policy_noise = v[5];
  h.noise_clip = v[6];
  h.exploration_noise = v[7];
  return h;
}

HyperparameterRanges HyperparameterRanges::paper(AgentKind kind) {
  HyperparameterRanges r;
  if (kind == AgentKind::kTd3) r.reward_scaling = {1, 1};
  return r;
}

AgentHyperparameters HyperparameterRanges::draw(Rng& rng) const {
  auto u = [&rng](const Range& r) { return r.first + (r.second - r.first) * rng.uniform(); };
  AgentHyperparameters h;
  // One draw each, in this order, whatever the kind: the same key gives the same values.
  h.discount = u(discount);
  h.policy_learning_rate = u(policy_learning_rate);
  h.critic_learning_rate = u(critic_learning_rate);
  h.alpha_learning_rate = u(alpha_learning_rate);
  h.reward_scaling = u(reward_scaling);
  h.policy_noise = u(policy_noise);
  h.noise_clip = u(noise_clip);
  h.exploration_noise = u(exploration_noise);
  return h;
}

Agent::Agent(const AgentShape& shape, const AgentHyperparameters& hyperparameters, uint64_t init_key)
    : shape_(shape),
      hyperparameters_(hyperparameters),
      buffer_(shape.buffer_capacity, shape.obs_dim, shape.action_dim, shape.state_dim) {
  if (shape_.kind == AgentKind::kSac)
    sac_.emplace(shape_.obs_dim, shape_.action_dim, sac_settings(), init_key);
  else
    td3_.emplace(shape_.obs_dim, shape_.action_dim, td3_settings(), init_key);
}

SacSettings Agent::sac_settings() const {
  SacSettings s;
  s.policy_hidden = shape_.policy_hidden;
  s.critic_hidden = shape_.critic_hidden;
  s.policy_learning_rate = hyperparameters_.policy_learning_rate;
  s.critic_learning_rate = hyperparameters_.critic_learning_rate;
  s.alpha_learning_rate = hyperparameters_.alpha_learning_rate;
  s.discount = hyperparameters_.discount;
  s.reward_scaling = hyperparameters_.reward_scaling;
  s.tau = shape_.tau;
  s.batch_size = shape_.batch_size;
  return s;
}

Td3Settings Agent::td3_settings() const {
  Td3Settings s;
  s.policy_hidden = shape_.policy_hidden;
  s.critic_hidden = shape_.critic_hidden;
  s.critic_learning_rate = hyperparameters_.critic_learning_rate;
  s.greedy_learning_rate = hyperparameters_.policy_learning_rate;
  s.discount = hyperparameters_.discount;
  s.reward_scaling = hyperparameters_.reward_scaling;
  s.tau = shape_.tau;
  s.policy_noise = hyperparameters_.policy_noise;
  s.noise_clip = hyperparameters_.noise_clip;
  s.batch_size = shape_.batch_size;
  return s;
}

const Eigen::VectorXf& Agent::policy() const { return sac_ ? sac_->policy() : td3_->greedy_policy(); }

float Agent::exploration() const {
  return sac_ ? 1.0f : static_cast<float>(hyperparameters_.exploration_noise);
}

AgentGenes Agent::genes() const {
  AgentGenes g;
  g.hyperparameters = hyperparameters_;
  const Eigen::VectorXf& c1 = sac_ ? sac_->critic1() : td3_->critic1();
  const Eigen::VectorXf& c2 = sac_ ? sac_->critic2() : td3_->critic2();
  g.learnables.resize(learnables_size(shape_));
  g.learnables.head(c1.size()) = c1;
  g.learnables.segment(c1.size(), c2.size()) = c2;
  if (sac_) g.learnables[g.learnables.size() - 1] = sac_->log_alpha();
  return g;
}

void Agent::adopt(const Eigen::VectorXf& policy, const AgentGenes& genes) {
  if (genes.learnables.size() != learnables_size(shape_))
    throw std::invalid_argument("agent: adopted genes of another shape");
  set_hyperparameters(genes.hyperparameters);
  const int64_t c = critic_network(shape_.obs_dim, shape_.action_dim, shape_.critic_hidden).parameter_count();
  const Eigen::VectorXf c1 = genes.learnables.head(c), c2 = genes.learnables.segment(c, c);
  if (sac_)
    sac_->adopt(policy, c1, c2, genes.learnables[genes.learnables.size() - 1]);
  else
    td3_->adopt(policy, c1, c2);
}

void Agent::set_hyperparameters(const AgentHyperparameters& h) {
  hyperparameters_ = h;
  // A learner of the new settings loads the old state: Adam's learning rates are the new
  // ones, its moments the old.
  if (sac_) {
    const std::string state = sac_->save();
    sac_.emplace(shape_.obs_dim, shape_.action_dim, sac_settings(), 0);
    sac_->load(state);
  } else {
    const std::string state = td3_->save();
    td3_.emplace(shape_.obs_dim, shape_.action_dim, td3_settings(), 0);
    td3_->load(state);
  }
}

void Agent::train(int first_step, int steps, uint64_t key) {
  if (buffer_.size() == 0) return;
  for (int i = first_step; i < first_step + steps; ++i) {
    if (sac_)
      sac_->train_step(buffer_, derive_key(key, static_cast<uint64_t>(i)));
    else
      td3_->train_step(buffer_, derive_key(key, static_cast<uint64_t>(i)));
  }
}

std::string Agent::save_learner() const { return sac_ ? sac_->save() : td3_->save(); }

void Agent::load_learner(const std::string& bytes) {
  if (sac_)
    sac_->load(bytes);
  else
    td3_->load(bytes);
}

std::string Agent::digest() const { return hex(sha256(save_learner() + buffer_.save())); }

int64_t Agent::learnables_size(const AgentShape& s) {
  const int64_t c = critic_network(s.obs_dim, s.action_dim, s.critic_hidden).parameter_count();
  return 2 * c + (s.kind == AgentKind::kSac ? 1 : 0);
}

uint64_t Agent::state_bytes(const AgentShape& s) {
  const uint64_t learner = [&] {
    if (s.kind == AgentKind::kSac) {
      SacSettings settings;
      settings.policy_hidden = s.policy_hidden;
      settings.critic_hidden = s.critic_hidden;
      return Sac::state_bytes(s.obs_dim, s.action_dim, settings);
    }
    Td3Settings settings;
    settings.policy_hidden = s.policy_hidden;
    settings.critic_hidden = s.critic_hidden;
    return Td3::state_bytes(s.obs_dim, s.action_dim, settings);
  }();
  return learner + ReplayBuffer::bytes_when_full(s.buffer_capacity, s.obs_dim, s.action_dim, s.state_dim);
}

}  // namespace qdfleet
