// Corrected metrics for uncertain tasks (MEMES Sec. 4.1.3: 512 re-evaluations per elite,
// added to an empty archive; archive loss, MEMES Sec. 4.2.1): every elite of a saved archive
// is evaluated again R times through the fleet, and the corrected archive holds, per elite, the
// median fitness and the per-dimension median descriptor over its valid evaluations (an
// elite without one is dropped), inserted into an empty archive of the same cells by the
// normal batch insertion. The archive loss is the percentage drop of the QD score from the
// original archive to the corrected one.
//
// The re-evaluation is an ordinary Experiment run by the ordinary Master (leases, faults,
// quarantine and HMAC all apply): its emitter asks, generation after generation, for a
// slice of the elites in ascending cell order, each as one base genotype with R candidates
// of scale 0, so R repeats cost one genotype on the wire.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "master/archive/metrics.h"
#include "master/emitters/emitter.h"
#include "master/run/experiment.h"
#include "master/run/master.h"
#include "proto/checkpoint.pb.h"

namespace qdfleet {

// Candidates per re-evaluation generation (whole elites: at least R). Bounds the master's
// memory and gives a generation boundary, a metrics update and an ETA every few seconds.
constexpr int kReevaluationCandidatesPerGeneration = 65536;
constexpr long kMaxReevaluations = 1L << 20;

// Median of `values` (an even count gives the mean of the two middle values). Reorders
// `values`. Precondition: not empty.
double median_of(std::vector<double>& values);

// What re-evaluation made of one elite of the original archive.
struct CorrectedElite {
  int original_cell = -1;
  double original_fitness = 0;
  int valid_evaluations = 0;  // 0: dropped
  double fitness = 0;         // median over the valid evaluations
  Eigen::VectorXd descriptor;  // per-dimension median over the valid evaluations
  int cell = -1;              // cell of the median descriptor; -1 when dropped
};

class ReevaluationEmitter final : public Emitter {
 public:
  // Re-evaluates every elite of `original` (copied) `repeats` times, `elites_per_generation`
  // elites per generation in ascending cell order (which also breaks ties between corrected
  // elites landing in one cell: the lower original cell wins). Throws std::invalid_argument on
  // repeats < 1 or elites_per_generation < 1.
  ReevaluationEmitter(const Archive& original, int repeats, int elites_per_generation);

  int elites() const { return static_cast<int>(elites_.size()); }
  int repeats() const { return repeats_; }
  uint64_t generations() const;
  const std::vector<CorrectedElite>& results() const { return elites_; }
  // Evaluations that came back invalid, or never came back (quarantined units).
  uint64_t invalid_evaluations() const { return invalid_; }

 private:
  // Generation k: elites [k * elites_per_generation, ...), each one base and `repeats`
  // candidates of scale 0. Empty past the last generation.
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  // Medians of the generation's elites over their valid evaluations (valid flag, finite
  // fitness and descriptor); the elites with at least one are offered to `archive`.
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  int repeats_;
  int per_generation_;
  Eigen::MatrixXf genotypes_;  // genotype_dim x elites, ascending original cell
  std::vector<CorrectedElite> elites_;
  uint64_t invalid_ = 0;
  std::vector<double> scratch_;
};

// Everything one re-evaluation needs: the source checkpoint and its experiment, and the
// experiment the master runs.
struct Reevaluation {
  std::string checkpoint_path;
  checkpoint::Checkpoint source;  // as read, kept to write the corrected checkpoint
  Experiment original;
  Experiment experiment;          // the re-evaluation the master runs
  ReevaluationEmitter* emitter = nullptr;  // owned by experiment
};

// Builds the re-evaluation of `original`: the same config, task and cells (locator shared),
// an empty archive, a ReevaluationEmitter, synchronous mode, a budget of elites x repeats
// evaluations in as many generations as needed, no periodic checkpoints, and episode seeds
// from their own stream (config seed derive_key(seed, Stream::kReevaluation)), so they
// differ from every seed of the original run. Throws ConfigError on an empty archive or
// repeats outside [1, kMaxReevaluations].
Reevaluation make_reevaluation(std::string checkpoint_path, checkpoint::Checkpoint source,
                               Experiment original, int repeats,
                               int candidates_per_generation = kReevaluationCandidatesPerGeneration);

struct ReevaluationReport {
  int repeats = 0;
  int elites = 0;
  Metrics original;
  Metrics corrected;
  double archive_loss_percent = 0;  // NaN when the original QD score is 0
  int elites_dropped = 0;    // no valid evaluation
  int elites_moved = 0;      // median descriptor in another cell than the original one
  int elites_displaced = 0;  // kept out of their corrected cell by a better corrected elite
  uint64_t invalid_evaluations = 0;
};

// 100 * (original QD score - corrected QD score) / original QD score; NaN when the original
// QD score is 0.
double archive_loss_percent(const Metrics& original, const Metrics& corrected);

// Compares the original archive with the corrected one once the master has finished.
ReevaluationReport reevaluation_report(const Reevaluation& r);

// One JSON line: the re-evaluation's own counters (from the master's summary) and the
// original and corrected metrics, flat keys.
std::string reevaluation_json(const ReevaluationReport& report, const RunSummary& summary);

// The source checkpoint with its archive replaced by the corrected one (config, counters and
// emitter state unchanged, so qd-archive reads it and --resume continues from it).
checkpoint::Checkpoint corrected_checkpoint(const Reevaluation& r);

// Per elite: original cell and fitness, valid evaluations, median fitness and descriptor,
// corrected cell, and whether it is the elite of that cell in the corrected archive.
// Throws std::runtime_error when the file cannot be written.
void write_corrected_elites_csv(const Reevaluation& r, const std::string& path);

}  // namespace qdfleet
