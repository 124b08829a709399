// What the ES-based emitters (ES family, ME-ES, MEMES) share: an ES member (optimiser plus
// what is known of its mean), the novelty scorer, the batch layout of one ES step, and the
// scores an ES step ranks.
//
// One ES step of a member at generation t is a group of candidates in the batch:
//   [its mean (optional)] [sample 0 .. sample N-1]
// where sample i = perturb(mean, noise_key(t, i / 2), +/- sigma). The mean is evaluated to be
// offered to the archive; the samples' scores give the gradient.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "master/archive/archive.h"
#include "master/archive/candidate_batch.h"
#include "master/emitters/emitter.h"
#include "master/emitters/es_optimizer.h"
#include "master/emitters/novelty_archive.h"
#include "proto/emitters/es_common.pb.h"
#include "proto/emitters/es_state.pb.h"

namespace qdfleet {

struct EsMember {
  EsOptimizer es;
  bool explore = false;  // optimises novelty rather than fitness
  int stale = 0;         // generations since an offer of this member entered the archive
  // The last evaluation of the current mean (evaluated is false once the mean moved).
  bool evaluated = false;
  bool valid = false;
  double fitness = 0;
  Eigen::VectorXd descriptor;
  // Restarted from an elite: the mean is in the archive already, so the next step
  // evaluates only the samples around it.
  bool restarted = false;
};

// Optimiser settings from the config; the algorithm's defaults where a field is unset.
EsParameters es_parameters(const config::EsParameters& config, int default_population,
                           float default_l2 = 0.0f);

// Checks of the shared settings; `where` names them ("emitter.memes.es"). Throw ConfigError.
void validate_es_parameters(const config::EsParameters& config, const std::string& where);
void validate_novelty(const config::NoveltyConfig& config, const std::string& where);

// Bytes of one member's optimiser (mean and Adam moments) and of a novelty archive's
// points at their configured size (a growable one: its initial size).
uint64_t es_member_bytes(const TaskSpec& spec);
uint64_t novelty_bytes(const config::NoveltyConfig& config, const TaskSpec& spec);
// `members` ES optimisers of `population` samples each (plus its mean) sharing one novelty
// archive: the footprint of the ES emitters (emitter.h).
EmitterFootprint es_footprint(uint64_t members, int population, const config::NoveltyConfig& novelty,
                              const TaskSpec& spec);

// A random initial genotype (uniform in the task's initialisation box), keyed by `key`.
Eigen::VectorXf random_genotype(const TaskSpec& spec, uint64_t key);

// Members with uniform random means; member m's noise key is derive_key(seed, kEs, m).
std::vector<EsMember> make_members(int count, const EsParameters& parameters,
                                   const TaskSpec& spec, uint64_t seed);

// Appends member's step `step` to `batch` ([mean] if with_mean, then the samples).
// Returns the index of its first candidate.
int append_es_step(CandidateBatch& batch, const EsOptimizer& es, uint64_t step, bool with_mean);

// Restarts `member` from `genotype` with a fresh optimiser (restarted: no mean evaluated
// at its next step).
void restart_member(EsMember& member, const Eigen::Ref<const Eigen::VectorXf>& genotype);

// The ES step of `member` from its samples' objective values (higher is better); invalid
// samples rank below every valid one. No step when fewer than two samples are valid.
// The new mean is clipped into the genotype bounds. Returns whether a step was taken.
bool es_step(EsMember& member, uint64_t step, const Eigen::VectorXd& objective,
             const std::vector<uint8_t>& valid, const TaskSpec& spec);

// Centred ranks of `objective`, invalid entries below every valid one.
Eigen::VectorXf ranks_valid_first(const Eigen::VectorXd& objective, const std::vector<uint8_t>& valid);

// Novelty against the configured source: a FIFO or growing novelty archive kept here, or
// the archive's elites.
class NoveltyScorer {
 public:
  NoveltyScorer(const config::NoveltyConfig& config, int descriptor_dim);
  // Adds the valid columns of `descriptors` (ignored for the elites source).
  void add(const Eigen::MatrixXd& descriptors, const std::vector<uint8_t>& valid);
  // Novelty of each column of `descriptors`.
  Eigen::VectorXd score(const Eigen::MatrixXd& descriptors, const Archive& archive);
  int k() const { return k_; }
  const NoveltyArchive& archive() const { return novelty_; }
  void save(checkpoint::NoveltyState* state) const { novelty_.save(state); }
  void load(const checkpoint::NoveltyState& state) { novelty_.load(state); }

 private:
  config::NoveltyConfig::Source source_;
  int k_;
  NoveltyArchive novelty_;
};

// Checkpoint form of the members (ES state, flags, last evaluation).
void save_members(const std::vector<EsMember>& members, checkpoint::EsEmitterState* state);
// Throws ConfigError when the state does not fit the members.
void load_members(const checkpoint::EsEmitterState& state, std::vector<EsMember>& members);

}  // namespace qdfleet
