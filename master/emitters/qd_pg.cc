#include "master/emitters/qd_pg.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/config_error.h"
#include "master/emitters/isoline.h"
#include "master/emitters/policy_gradient.h"

namespace qdfleet {

namespace {

// Sub-streams of the emitter's seed.
enum : uint64_t {
  kQualityInit = 11,
  kDiversityInit = 12,
  kQualityTraining = 13,
  kDiversityTraining = 14,
  kQualityPg = 15,
  kDiversityPg = 16,
};

uint64_t learner_key(uint64_t seed, uint64_t purpose) {
  return derive_key(seed, static_cast<uint64_t>(Stream::kLearner), purpose);
}

const std::string kWhere = "emitter.qd_pg";

}  // namespace

void QdPgEmitter::validate(const Config& c, const std::string& where) {
  for (const auto& [v, name] : {std::pair<uint32_t, const char*>{c.quality_pg_batch_size(), "quality_pg_batch_size"},
                                {c.diversity_pg_batch_size(), "diversity_pg_batch_size"},
                                {c.ga_batch_size(), "ga_batch_size"}})
    require(v <= 1000000, "config: " + where + "." + name + " must be <= 1e6");
  require(c.quality_pg_batch_size() + c.diversity_pg_batch_size() + c.ga_batch_size() >= 1,
          "config: " + where + ": quality_pg_batch_size + diversity_pg_batch_size + ga_batch_size must be >= 1");
  require(std::isfinite(c.iso_sigma()) && c.iso_sigma() >= 0, "config: " + where + ".iso_sigma must be finite and >= 0");
  require(std::isfinite(c.line_sigma()) && c.line_sigma() >= 0, "config: " + where + ".line_sigma must be finite and >= 0");
  require(c.initial_population() <= 1000000, "config: " + where + ".initial_population must be <= 1e6");
  require(std::isfinite(c.archive_acceptance_threshold()) && c.archive_acceptance_threshold() >= 0,
          "config: " + where + ".archive_acceptance_threshold must be finite and >= 0");
  require(c.archive_max_size() >= 1 && c.archive_max_size() <= 10000000,
          "config: " + where + ".archive_max_size must be in [1, 1e7]");
  require(c.num_nearest_neighb() >= 1 && c.num_nearest_neighb() <= 10000,
          "config: " + where + ".num_nearest_neighb must be in [1, 1e4]");
  require(std::isfinite(c.novelty_scaling_ratio()) && c.novelty_scaling_ratio() > 0,
          "config: " + where + ".novelty_scaling_ratio must be finite and > 0");
  require(c.threads() <= 1024, "config: " + where + ".threads must be <= 1024");
  validate_learner(c.learner(), where + ".learner");
}

StateArchiveSettings QdPgEmitter::state_archive_settings(const Config& c) {
  StateArchiveSettings s;
  s.acceptance_threshold = c.archive_acceptance_threshold();
  s.max_size = static_cast<int64_t>(c.archive_max_size());
  s.neighbours = static_cast<int>(c.num_nearest_neighb());
  s.scaling_ratio = c.novelty_scaling_ratio();
  return s;
}

EmitterFootprint QdPgEmitter::footprint(const Config& c, const TaskSpec& spec) {
  require_mdp(spec, kWhere);
  const TaskSpec::Mdp& m = spec.mdp;
  const uint64_t buffer = ReplayBuffer::bytes_when_full(static_cast<int64_t>(c.learner().replay_buffer_size()),
                                                        m.obs_dim, m.action_dim, m.state_dim);
  const uint64_t states = c.archive_max_size() * static_cast<uint64_t>(m.state_dim) * 4;
  const uint64_t batch = std::max<uint64_t>(c.quality_pg_batch_size() + c.diversity_pg_batch_size() + c.ga_batch_size(),
                                            c.initial_population());
  const uint64_t trajectories = batch * (m.episode_length + 1) * m.shape().row_width() * 4;
  const uint64_t learners = 2 * Td3::state_bytes(m.obs_dim, m.action_dim, td3_settings(c.learner(), spec));
  EmitterFootprint f;
  f.candidates = batch;
  f.state_bytes = buffer + states + learners + trajectories;
  f.saved_state_bytes = buffer + states + learners;
  return f;
}

QdPgEmitter::QdPgEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      spec_((require_mdp(spec, kWhere), spec)),
      seed_(seed),
      threads_(learner_threads(config.threads())),
      quality_(spec.mdp.obs_dim, spec.mdp.action_dim, td3_settings(config.learner(), spec),
               learner_key(seed, kQualityInit)),
      diversity_(spec.mdp.obs_dim, spec.mdp.action_dim, td3_settings(config.learner(), spec),
                 learner_key(seed, kDiversityInit)),
      buffer_(static_cast<int64_t>(config.learner().replay_buffer_size()), spec.mdp.obs_dim, spec.mdp.action_dim,
              spec.mdp.state_dim),
      states_(spec.mdp.state_dim, state_archive_settings(config)) {}

int QdPgEmitter::batch_size() const {
  return static_cast<int>(config_.quality_pg_batch_size() + config_.diversity_pg_batch_size() +
                          config_.ga_batch_size());
}

CandidateBatch QdPgEmitter::do_ask(uint64_t generation, const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kVariation), generation));
  const int g = archive.genotype_dim();
  const int n = batch_size();
  if (archive.filled() == 0)
    return CandidateBatch::from_genotypes(initial_genotypes(
        spec_, generation == 0 && config_.initial_population() > 0 ? static_cast<int>(config_.initial_population()) : n,
        rng));
  const bool learning = buffer_.size() > 0;
  const int nq = learning ? static_cast<int>(config_.quality_pg_batch_size()) : 0;
  const int nd = learning ? static_cast<int>(config_.diversity_pg_batch_size()) : 0;
  const int n_iso = n - nq - nd;
  const int q_pg = std::max(0, nq - 1), d_pg = std::max(0, nd - 1);
  Eigen::MatrixXf x(g, n);
  // Parents: the quality children's, the diversity children's, then the isoline pairs.
  const Eigen::MatrixXf parents = elites(archive, archive.sample_cells(q_pg + d_pg, rng), 0, q_pg + d_pg);
  std::vector<PolicyGradientWork::Job> jobs;
  for (int j = 0; j < q_pg + d_pg; ++j) {
    const bool quality = j < q_pg;
    const uint64_t child = static_cast<uint64_t>(quality ? j : j - q_pg);
    jobs.push_back({quality ? 0 : 1, quality ? j : nq + (j - q_pg),
                    derive_key(seed_, static_cast<uint64_t>(Stream::kLearner), quality ? kQualityPg : kDiversityPg,
                               generation, child)});
  }
  vary_by_policy_gradients(std::make_shared<PolicyGradientWork>(std::vector<const Td3*>{&quality_, &diversity_},
                                                                std::move(jobs), parents, config_.learner(), buffer_,
                                                                spec_),
                           x, threads_, [this] { keepalive(); }, policy_gradient_deferral());
  auto clipped = [&](const Eigen::VectorXf& p) {
    return Eigen::VectorXf(p.cwiseMax(spec_.genotype_lower).cwiseMin(spec_.genotype_upper));
  };
  if (nq > 0) x.col(nq - 1) = clipped(quality_.greedy_policy());
  if (nd > 0) x.col(nq + nd - 1) = clipped(diversity_.greedy_policy());
  if (n_iso > 0) {
    const std::vector<int> pairs = archive.sample_cells(2 * n_iso, rng);
    x.rightCols(n_iso) = isoline_variation(elites(archive, pairs, 0, n_iso), elites(archive, pairs, n_iso, n_iso),
                                           static_cast<float>(config_.iso_sigma()),
                                           static_cast<float>(config_.line_sigma()), spec_.genotype_lower,
                                           spec_.genotype_upper, rng);
  }
  return CandidateBatch::from_genotypes(x);
}

InsertStats QdPgEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                 const Evaluations& evaluations, Archive& archive) {
  const InsertStats stats = archive.add(offers(candidates, evaluations));
  const TrainingTimer timer(*this);
  // The generation's transitions' states enter the state archive as one batch, as QDax's
  // do (and the tree is rebuilt once).
  std::vector<const Trajectory*> valid;
  Eigen::Index transitions = 0;
  for (int i = 0; i < evaluations.size(); ++i) {
    if (!evaluations.valid[i] || i >= static_cast<int>(evaluations.trajectories.size())) continue;
    valid.push_back(&evaluations.trajectories[i]);
    buffer_.add(*valid.back());
    transitions += valid.back()->steps();
  }
  Eigen::MatrixXf states(spec_.mdp.state_dim, transitions);
  Eigen::Index at = 0;
  for (const Trajectory* t : valid) {
    states.middleCols(at, t->steps()) = t->states.leftCols(t->steps());
    at += t->steps();
  }
  if (transitions > 0) states_.insert(states);
  if (buffer_.size() == 0) return stats;
  const uint32_t steps = config_.learner().critic_training_steps();
  for (uint32_t step = 0; step < steps; ++step) {
    keepalive();
    quality_.train_step(buffer_, derive_key(seed_, static_cast<uint64_t>(Stream::kLearner), kQualityTraining,
                                            generation, step));
  }
  const Td3::Relabel novelty = [this](TransitionBatch& b) { b.rewards = states_.novelty(b.states); };
  for (uint32_t step = 0; step < steps; ++step) {
    keepalive();
    diversity_.train_step(buffer_,
                          derive_key(seed_, static_cast<uint64_t>(Stream::kLearner), kDiversityTraining, generation, step),
                          novelty);
  }
  return stats;
}

std::string QdPgEmitter::save_state() const {
  config::QdPgState state;
  state.set_quality(quality_.save());
  state.set_diversity(diversity_.save());
  state.set_replay_buffer(buffer_.save());
  state.set_state_archive(states_.save());
  return state.SerializeAsString();
}

void QdPgEmitter::load_state(const std::string& bytes) {
  config::QdPgState state;
  if (!state.ParseFromString(bytes) || !state.has_quality() || !state.has_diversity() || !state.has_replay_buffer() ||
      !state.has_state_archive())
    throw ConfigError("QD-PG state: not a QD-PG checkpoint");
  try {
    quality_.load(state.quality());
    diversity_.load(state.diversity());
    buffer_.load(state.replay_buffer());
    states_.load(state.state_archive());
  } catch (const std::runtime_error& e) {
    throw ConfigError(std::string("QD-PG state: ") + e.what() + " (another config?)");
  }
}

}  // namespace qdfleet
