#include "master/emitters/policy_gradient.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "common/config_error.h"

namespace qdfleet {

void validate_learner(const config::Td3Learner& c, const std::string& where) {
  require(c.critic_training_steps() <= 1000000, "config: " + where + ".critic_training_steps must be <= 1e6");
  require(c.pg_training_steps() <= 1000000, "config: " + where + ".pg_training_steps must be <= 1e6");
  require(c.replay_buffer_size() >= 1 && c.replay_buffer_size() <= 100000000,
          "config: " + where + ".replay_buffer_size must be in [1, 1e8]");
  for (uint32_t h : c.critic_hidden())
    require(h >= 1 && h <= 4096, "config: " + where + ".critic_hidden sizes must be in [1, 4096]");
  for (const auto& [v, name] : {std::pair<double, const char*>{c.critic_learning_rate(), "critic_learning_rate"},
                                {c.greedy_learning_rate(), "greedy_learning_rate"},
                                {c.pg_learning_rate(), "pg_learning_rate"}})
    require(std::isfinite(v) && v > 0 && v <= 1, "config: " + where + "." + name + " must be in (0, 1]");
  require(std::isfinite(c.discount()) && c.discount() >= 0 && c.discount() <= 1,
          "config: " + where + ".discount must be in [0, 1]");
  require(std::isfinite(c.reward_scaling()) && c.reward_scaling() > 0,
          "config: " + where + ".reward_scaling must be finite and > 0");
  require(std::isfinite(c.soft_tau_update()) && c.soft_tau_update() > 0 && c.soft_tau_update() < 1,
          "config: " + where + ".soft_tau_update must be in (0, 1)");
  require(std::isfinite(c.policy_noise()) && c.policy_noise() >= 0, "config: " + where + ".policy_noise must be finite and >= 0");
  require(std::isfinite(c.noise_clip()) && c.noise_clip() >= 0, "config: " + where + ".noise_clip must be finite and >= 0");
  require(c.policy_delay() >= 1 && c.policy_delay() <= 1000, "config: " + where + ".policy_delay must be in [1, 1000]");
  require(c.transitions_batch_size() >= 1 && c.transitions_batch_size() <= 65536,
          "config: " + where + ".transitions_batch_size must be in [1, 65536]");
}

Td3Settings td3_settings(const config::Td3Learner& c, const TaskSpec& spec) {
  Td3Settings s;
  s.policy_hidden = spec.mdp.policy_hidden;
  if (c.critic_hidden_size() > 0) s.critic_hidden.assign(c.critic_hidden().begin(), c.critic_hidden().end());
  s.critic_learning_rate = c.critic_learning_rate();
  s.greedy_learning_rate = c.greedy_learning_rate();
  s.discount = c.discount();
  s.reward_scaling = c.reward_scaling();
  s.tau = c.soft_tau_update();
  s.policy_noise = c.policy_noise();
  s.noise_clip = c.noise_clip();
  s.policy_delay = static_cast<int>(c.policy_delay());
  s.batch_size = static_cast<int>(c.transitions_batch_size());
  return s;
}

void require_mdp(const TaskSpec& spec, const std::string& emitter) {
  if (!spec.is_mdp())
    throw ConfigError("config: " + emitter + " needs a task that is a Markov decision process (a "
                      "closed-loop policy with a reward every step); task '" + spec.name +
                      "' is not: use map_elites, memes or the ES family for it");
  if (spec.mdp.tanh_gaussian)
    throw ConfigError("config: " + emitter + " trains TD3 policies; task.robot.policy_head TANH_GAUSSIAN is "
                      "SAC's (pbt_me with sac agents): use DETERMINISTIC");
}

int learner_threads(uint32_t configured) {
  return configured > 0 ? static_cast<int>(configured)
                        : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

Eigen::MatrixXf elites(const Archive& archive, const std::vector<int>& cells, int first, int count) {
  Eigen::MatrixXf p(archive.genotype_dim(), count);
  for (int j = 0; j < count; ++j) p.col(j) = archive.genotypes().col(cells[first + j]);
  return p;
}

PolicyGradientWork::PolicyGradientWork(std::vector<const Td3*> learners, std::vector<Job> jobs, Eigen::MatrixXf parents,
                                       const config::Td3Learner& settings, const ReplayBuffer& buffer,
                                       const TaskSpec& spec)
    : learners_(std::move(learners)),
      jobs_(std::move(jobs)),
      parents_(std::move(parents)),
      children_(parents_.rows(), parents_.cols()),
      settings_(settings),
      buffer_(buffer),
      lower_(spec.genotype_lower),
      upper_(spec.genotype_upper),
      has_(new std::atomic<uint8_t>[std::max<size_t>(jobs_.size(), 1)]),
      missing_(static_cast<int>(jobs_.size())) {
  for (size_t i = 0; i < jobs_.size(); ++i) has_[i] = 0;
}

Eigen::VectorXf PolicyGradientWork::compute(int i) const {
  const Job& j = job(i);
  return learners_[static_cast<size_t>(j.learner)]->improve_policy(
      parents_.col(i), static_cast<int>(settings_.pg_training_steps()), settings_.pg_learning_rate(), buffer_, j.key);
}

void PolicyGradientWork::set_child(int i, const Eigen::VectorXf& child) {
  if (has_child(i)) return;
  children_.col(i) = child;
  has_[static_cast<size_t>(i)] = 1;
  --missing_;
}

void PolicyGradientWork::compute_all(int threads, const std::function<void()>& keepalive) {
  const int n = size();
  // Each thread computes its own children into its own columns; the flags are set after.
  auto work = [&](int first) {
    for (int i = first; i < n; i += threads) {
      if (first == 0 && keepalive) keepalive();  // the calling thread's
      if (!has_child(i)) children_.col(i) = compute(i);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& t : pool) t.join();
  for (int i = 0; i < n; ++i) has_[static_cast<size_t>(i)] = 1;
  missing_ = 0;
}

void PolicyGradientWork::write_children(Eigen::MatrixXf& x) const {
  for (int i = 0; i < size(); ++i) x.col(job(i).candidate) = children_.col(i).cwiseMax(lower_).cwiseMin(upper_);
}

void PolicyGradientWork::write_children(CandidateBatch& batch) const {
  for (int i = 0; i < size(); ++i) {
    const int c = job(i).candidate;
    if (c < batch.size()) batch.set_base(batch.base_of(c), children_.col(i).cwiseMax(lower_).cwiseMin(upper_));
  }
}

void vary_by_policy_gradients(std::shared_ptr<PolicyGradientWork> work, Eigen::MatrixXf& x, int threads,
                              const std::function<void()>& keepalive,
                              const std::function<void(std::shared_ptr<PolicyGradientWork>)>& defer) {
  if (work->size() == 0) return;
  if (defer) {
    for (int i = 0; i < work->size(); ++i) x.col(work->job(i).candidate) = work->parents().col(i);
    defer(std::move(work));
    return;
  }
  work->compute_all(threads, keepalive);
  work->write_children(x);
}

}  // namespace qdfleet
