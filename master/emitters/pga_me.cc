#include "master/emitters/pga_me.h"

#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include "common/config_error.h"
#include "master/emitters/isoline.h"

namespace qdfleet {

namespace {

// Sub-streams of the emitter's seed.
enum : uint64_t { kLearnerInit = 1, kTraining = 2, kPolicyGradient = 3 };

uint64_t learner_key(uint64_t seed, uint64_t purpose) {
  return derive_key(seed, static_cast<uint64_t>(Stream::kLearner), purpose);
}

void require_rate(double v, const std::string& what) {
  require(std::isfinite(v) && v > 0 && v < 1, "config: " + what + " must be in (0, 1)");
}

}  // namespace

void PgaMeEmitter::validate(const Config& c, const std::string& where) {
  require(c.batch_size() >= 2 && c.batch_size() <= 1000000,
          "config: " + where + ".batch_size must be in [2, 1e6] (the greedy actor is one of them)");
  require(c.proportion_pg() >= 0 && c.proportion_pg() <= 1,
          "config: " + where + ".proportion_pg must be in [0, 1]");
  require(std::isfinite(c.iso_sigma()) && c.iso_sigma() >= 0, "config: " + where + ".iso_sigma must be finite and >= 0");
  require(std::isfinite(c.line_sigma()) && c.line_sigma() >= 0, "config: " + where + ".line_sigma must be finite and >= 0");
  require(c.initial_population() <= 1000000, "config: " + where + ".initial_population must be <= 1e6");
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
  require_rate(c.soft_tau_update(), where + ".soft_tau_update");
  require(std::isfinite(c.policy_noise()) && c.policy_noise() >= 0, "config: " + where + ".policy_noise must be finite and >= 0");
  require(std::isfinite(c.noise_clip()) && c.noise_clip() >= 0, "config: " + where + ".noise_clip must be finite and >= 0");
  require(c.policy_delay() >= 1 && c.policy_delay() <= 1000, "config: " + where + ".policy_delay must be in [1, 1000]");
  require(c.transitions_batch_size() >= 1 && c.transitions_batch_size() <= 65536,
          "config: " + where + ".transitions_batch_size must be in [1, 65536]");
  require(c.threads() <= 1024, "config: " + where + ".threads must be <= 1024");
}

Td3Settings PgaMeEmitter::td3_settings(const Config& c, const TaskSpec& spec) {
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

namespace {

void require_mdp(const TaskSpec& spec) {
  if (!spec.is_mdp())
    throw ConfigError("config: emitter.pga_me needs a task that is a Markov decision process (a "
                      "closed-loop policy with a reward every step); task '" + spec.name +
                      "' is not: use map_elites, memes or the ES family for it");
}

}  // namespace

EmitterFootprint PgaMeEmitter::footprint(const Config& c, const TaskSpec& spec) {
  require_mdp(spec);
  const uint64_t buffer = ReplayBuffer::bytes_when_full(static_cast<int64_t>(c.replay_buffer_size()),
                                                        spec.mdp.obs_dim, spec.mdp.action_dim);
  // The buffer, and twice its bytes while a checkpoint is written (the emitter state, then
  // the file's bytes); one generation's trajectories wait in the batch.
  const uint64_t trajectories = static_cast<uint64_t>(std::max(c.batch_size(), c.initial_population())) *
                                (spec.mdp.episode_length + 1) * spec.mdp.shape().row_width() * 4;
  return {std::max<uint64_t>(c.batch_size(), c.initial_population()),
          3 * buffer + Td3::state_bytes(spec.mdp.obs_dim, spec.mdp.action_dim, td3_settings(c, spec)) +
              trajectories};
}

PgaMeEmitter::PgaMeEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      spec_((require_mdp(spec), spec)),
      seed_(seed),
      isoline_children_(static_cast<int>(std::lround(config.batch_size() * (1.0 - config.proportion_pg())))),
      threads_(config.threads() > 0 ? static_cast<int>(config.threads())
                                    : std::max(1, static_cast<int>(std::thread::hardware_concurrency()))),
      td3_(spec.mdp.obs_dim, spec.mdp.action_dim, td3_settings(config, spec), learner_key(seed, kLearnerInit)),
      buffer_(static_cast<int64_t>(config.replay_buffer_size()), spec.mdp.obs_dim, spec.mdp.action_dim) {
  isoline_children_ = std::min<int>(isoline_children_, static_cast<int>(config.batch_size()) - 1);
}

CandidateBatch PgaMeEmitter::do_ask(uint64_t generation, const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kVariation), generation));
  const int g = archive.genotype_dim();
  if (archive.filled() == 0) {
    const int n = generation == 0 && config_.initial_population() > 0
                      ? static_cast<int>(config_.initial_population())
                      : static_cast<int>(config_.batch_size());
    Eigen::MatrixXf x(g, n);
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < g; ++k)
        x(k, j) = spec_.init_lower[k] + (spec_.init_upper[k] - spec_.init_lower[k]) * static_cast<float>(rng.uniform());
    return CandidateBatch::from_genotypes(x);
  }
  const int n = static_cast<int>(config_.batch_size());
  // Without transitions (every earlier evaluation invalid) there is nothing to learn from:
  // isoline children take the places of the policy-gradient ones and the greedy actor.
  const bool learning = buffer_.size() > 0;
  const int n_iso = learning ? isoline_children_ : n;
  const int n_pg = learning ? n - n_iso - 1 : 0;
  Eigen::MatrixXf x(g, n);
  auto parents = [&](const std::vector<int>& cells, int first, int count) {
    Eigen::MatrixXf p(g, count);
    for (int j = 0; j < count; ++j) p.col(j) = archive.genotypes().col(cells[first + j]);
    return p;
  };
  if (n_iso > 0) {
    const std::vector<int> cells = archive.sample_cells(2 * n_iso, rng);
    x.leftCols(n_iso) = isoline_variation(parents(cells, 0, n_iso), parents(cells, n_iso, n_iso),
                                          static_cast<float>(config_.iso_sigma()),
                                          static_cast<float>(config_.line_sigma()),
                                          spec_.genotype_lower, spec_.genotype_upper, rng);
  }
  if (n_pg > 0) {
    const std::vector<int> cells = archive.sample_cells(n_pg, rng);
    const Eigen::MatrixXf p = parents(cells, 0, n_pg);
    // Each child on its own: child j is the same whichever thread computes it.
    auto work = [&](int first) {
      for (int j = first; j < n_pg; j += threads_) {
        if (first == 0) keepalive();  // the calling thread's
        const uint64_t key = derive_key(seed_, static_cast<uint64_t>(Stream::kLearner), kPolicyGradient,
                                        generation, static_cast<uint64_t>(j));
        x.col(n_iso + j) = td3_.improve_policy(p.col(j), static_cast<int>(config_.pg_training_steps()),
                                               config_.pg_learning_rate(), buffer_, key)
                               .cwiseMax(spec_.genotype_lower)
                               .cwiseMin(spec_.genotype_upper);
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < std::min(threads_, n_pg); ++t) pool.emplace_back(work, t);
    work(0);
    for (std::thread& t : pool) t.join();
  }
  if (learning) x.col(n - 1) = td3_.greedy_policy().cwiseMax(spec_.genotype_lower).cwiseMin(spec_.genotype_upper);
  return CandidateBatch::from_genotypes(x);
}

InsertStats PgaMeEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                  const Evaluations& evaluations, Archive& archive) {
  const InsertStats stats = archive.add(offers(candidates, evaluations));
  const TrainingTimer timer(*this);
  for (int i = 0; i < evaluations.size(); ++i)
    if (evaluations.valid[i] && i < static_cast<int>(evaluations.trajectories.size()))
      buffer_.add(evaluations.trajectories[i]);
  if (buffer_.size() == 0) return stats;
  for (uint32_t step = 0; step < config_.critic_training_steps(); ++step) {
    keepalive();
    td3_.train_step(buffer_, derive_key(seed_, static_cast<uint64_t>(Stream::kLearner), kTraining,
                                        generation, step));
  }
  return stats;
}

std::string PgaMeEmitter::save_state() const {
  config::PgaMeState state;
  state.set_td3(td3_.save());
  state.set_replay_buffer(buffer_.save());
  return state.SerializeAsString();
}

void PgaMeEmitter::load_state(const std::string& bytes) {
  config::PgaMeState state;
  if (!state.ParseFromString(bytes) || !state.has_td3() || !state.has_replay_buffer())
    throw ConfigError("PGA-ME state: not a PGA-ME checkpoint");
  try {
    td3_.load(state.td3());
    buffer_.load(state.replay_buffer());
  } catch (const std::runtime_error& e) {
    throw ConfigError(std::string("PGA-ME state: ") + e.what() + " (another config?)");
  }
}

}  // namespace qdfleet
