#include "master/emitters/pga_me.h"

#include <google/protobuf/unknown_field_set.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/config_error.h"
#include "master/emitters/isoline.h"
#include "master/emitters/policy_gradient.h"

namespace qdfleet {

namespace {

// Sub-streams of the emitter's seed.
enum : uint64_t { kLearnerInit = 1, kTraining = 2, kPolicyGradient = 3 };

uint64_t learner_key(uint64_t seed, uint64_t purpose) {
  return derive_key(seed, static_cast<uint64_t>(Stream::kLearner), purpose);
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
  require(c.threads() <= 1024, "config: " + where + ".threads must be <= 1024");
  // Fields an earlier version had, which this one would ignore (pga_me.proto's reserved ones).
  require(c.GetReflection()->GetUnknownFields(c).empty(),
          "config: " + where + " holds the learner's settings as an earlier version kept them (beside batch_size, "
          "not in " + where + ".learner): a checkpoint of that version keeps its archive (qd-archive reads it) "
          "but cannot resume here");
  validate_learner(c.learner(), where + ".learner");
}

EmitterFootprint PgaMeEmitter::footprint(const Config& c, const TaskSpec& spec) {
  require_mdp(spec, "emitter.pga_me");
  const uint64_t buffer = ReplayBuffer::bytes_when_full(static_cast<int64_t>(c.learner().replay_buffer_size()),
                                                        spec.mdp.obs_dim, spec.mdp.action_dim);
  // The buffer, and twice its bytes while a checkpoint is written (the emitter state, then
  // the file's bytes); one generation's trajectories wait in the batch.
  const uint64_t trajectories = static_cast<uint64_t>(std::max(c.batch_size(), c.initial_population())) *
                                (spec.mdp.episode_length + 1) * spec.mdp.shape().row_width() * 4;
  const uint64_t learner = Td3::state_bytes(spec.mdp.obs_dim, spec.mdp.action_dim, td3_settings(c.learner(), spec));
  EmitterFootprint f;
  f.candidates = std::max<uint64_t>(c.batch_size(), c.initial_population());
  f.state_bytes = buffer + learner + trajectories;
  f.saved_state_bytes = buffer + learner;
  return f;
}

PgaMeEmitter::PgaMeEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      learner_(config.learner()),
      spec_((require_mdp(spec, "emitter.pga_me"), spec)),
      seed_(seed),
      isoline_children_(static_cast<int>(std::lround(config.batch_size() * (1.0 - config.proportion_pg())))),
      threads_(learner_threads(config.threads())),
      td3_(spec.mdp.obs_dim, spec.mdp.action_dim, td3_settings(learner_, spec), learner_key(seed, kLearnerInit)),
      buffer_(static_cast<int64_t>(config.learner().replay_buffer_size()), spec.mdp.obs_dim, spec.mdp.action_dim) {
  isoline_children_ = std::min<int>(isoline_children_, static_cast<int>(config.batch_size()) - 1);
}

CandidateBatch PgaMeEmitter::do_ask(uint64_t generation, const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kVariation), generation));
  const int g = archive.genotype_dim();
  if (archive.filled() == 0)
    return CandidateBatch::from_genotypes(initial_genotypes(
        spec_, generation == 0 && config_.initial_population() > 0 ? static_cast<int>(config_.initial_population())
                                                                    : static_cast<int>(config_.batch_size()),
        rng));
  const int n = static_cast<int>(config_.batch_size());
  // Without transitions (every earlier evaluation invalid) there is nothing to learn from:
  // isoline children take the places of the policy-gradient ones and the greedy actor.
  const bool learning = buffer_.size() > 0;
  const int n_iso = learning ? isoline_children_ : n;
  const int n_pg = learning ? n - n_iso - 1 : 0;
  Eigen::MatrixXf x(g, n);
  if (n_iso > 0) {
    const std::vector<int> cells = archive.sample_cells(2 * n_iso, rng);
    x.leftCols(n_iso) = isoline_variation(elites(archive, cells, 0, n_iso), elites(archive, cells, n_iso, n_iso),
                                          static_cast<float>(config_.iso_sigma()),
                                          static_cast<float>(config_.line_sigma()),
                                          spec_.genotype_lower, spec_.genotype_upper, rng);
  }
  if (n_pg > 0) {
    const std::vector<int> cells = archive.sample_cells(n_pg, rng);
    std::vector<PolicyGradientWork::Job> jobs(n_pg);
    for (int j = 0; j < n_pg; ++j)
      jobs[j] = {0, n_iso + j,
                 derive_key(seed_, static_cast<uint64_t>(Stream::kLearner), kPolicyGradient, generation,
                            static_cast<uint64_t>(j))};
    vary_by_policy_gradients(std::make_shared<PolicyGradientWork>(std::vector<const Td3*>{&td3_}, std::move(jobs),
                                                                  elites(archive, cells, 0, n_pg), learner_, buffer_,
                                                                  spec_),
                             x, threads_, [this] { keepalive(); }, policy_gradient_deferral());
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
  for (uint32_t step = 0; step < learner_.critic_training_steps(); ++step) {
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
