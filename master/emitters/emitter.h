// The emitter half of an algorithm: ask() proposes candidates, tell() takes their
// evaluations. It knows nothing of LCM or workers: the master is its scoring function.
// What only some algorithms do (trajectories, deferred work, attachments) are the small
// interfaces of emitter_capabilities.h, which an emitter derives from beside this one.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "master/archive/archive.h"
#include "master/archive/candidate_batch.h"
#include "common/learning/trajectory.h"

namespace qdfleet {

// The evaluations of a CandidateBatch, column i = candidate i.
struct Evaluations {
  Eigen::VectorXd fitness;      // n
  Eigen::MatrixXd descriptors;  // descriptor_dim x n
  std::vector<uint8_t> valid;   // n; 0 = invalid (dead, failed, quarantined, ...)
  // n when the batch asked for trajectories (LearnsFromTrajectories and
  // CandidateBatch::trajectories_wanted), else empty; an invalid candidate's has no steps.
  std::vector<Trajectory> trajectories;
  // n for a task with episodes (TaskSpec::episode_length > 0), else empty: the control steps
  // each candidate's episode ran, 0 for an invalid one.
  std::vector<int32_t> steps;
  int size() const { return static_cast<int>(fitness.size()); }
  Evaluations slice(int first, int count) const;
};

// Candidates `indices` of a batch with their evaluations, ready for Archive::add.
EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations,
                      const std::vector<int>& indices);
// All of them.
EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations);
// offers() whose genotypes are built only for the candidates that enter the archive; it
// refers to `candidates`, which must outlive it.
EvaluatedBatch lazy_offers(const CandidateBatch& candidates, const Evaluations& evaluations);

// Master-side time of an emitter, accumulated (benchmarks split a generation with it).
struct EmitterTimes {
  double ask_s = 0;      // proposing candidates
  double novelty_s = 0;  // novelty scores and novelty-archive upkeep
  double training_s = 0; // deep-RL learners: critic and greedy-actor training
  double tell_s = 0;     // the rest of tell(): ES updates, archive insertion
};

// What an algorithm's settings will make it hold, known before it is built (the config's
// memory estimate): the most candidates one generation asks for, and the bytes of its own
// state besides them (ES means and moments, novelty archives), and what it keeps for each
// archive elite besides the archive's own (PBT-ME's agent genes); and the largest its saved
// state (save_state) may become, elites' part apart (a checkpoint holds it twice while it is
// written: the state, then the file's bytes), and its attachments (HasAttachments: held
// once, the file is written from them).
struct EmitterFootprint {
  uint64_t candidates = 0;
  uint64_t state_bytes = 0;
  uint64_t bytes_per_elite = 0;
  uint64_t saved_state_bytes = 0;
  uint64_t saved_bytes_per_elite = 0;
  uint64_t saved_attachment_bytes = 0;
  // What to change when the state does not fit the machine (CMA-ME: the separable
  // variant); empty for the general advice.
  std::string memory_advice{};
};

class Emitter {
 public:
  virtual ~Emitter() = default;
  // Candidates of `generation`. Deterministic: a pure function of the emitter state, the
  // archive and the generation number (the RNG is keyed by it). Timed as ask.
  CandidateBatch ask(uint64_t generation, const Archive& archive);
  // The evaluations of ask(generation), possibly truncated to the budget; in asynchronous
  // mode (only for an algorithm whose registry row says so, registry.h) one work unit's
  // share at a time. Timed as tell, less its novelty and training time.
  InsertStats tell(uint64_t generation, const CandidateBatch& candidates,
                   const Evaluations& evaluations, Archive& archive);
  // How many of `candidates` (ask()'s batch, possibly cut by the budget, before it is told)
  // the algorithm's paper counts as evaluations: MEMES and the ES family count the samples
  // of their steps, not the evaluations of the means they offer. Default: all of them.
  virtual int counted_evaluations(const CandidateBatch& candidates) const { return candidates.size(); }
  // The environment steps of `evaluations` (of ask()'s batch, as for counted_evaluations)
  // that the algorithm spends (budget.max_environment_steps): by default every step every
  // episode ran; PBT does not count the evaluations of its passive archive.
  virtual uint64_t counted_environment_steps(const CandidateBatch& candidates, const Evaluations& evaluations) const;
  // Opaque state for checkpoints; empty when the emitter is stateless.
  virtual std::string save_state() const { return {}; }
  // Throws ConfigError on a state it cannot read.
  virtual void load_state(const std::string& /*state*/) {}

  const EmitterTimes& times() const { return times_; }
  // Called now and then (at most once a second) during long ask() and tell() calls, on the
  // caller's thread: the master publishes its STATUS with it, so a fleet does not take a
  // learner's minutes of training for a dead master.
  void set_keepalive(std::function<void()> keepalive) { keepalive_ = std::move(keepalive); }

 protected:
  // The algorithm: what ask() and tell() do.
  virtual CandidateBatch do_ask(uint64_t generation, const Archive& archive) = 0;
  virtual InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                              const Evaluations& evaluations, Archive& archive) = 0;

  // While one lives, time counts as `phase` of EmitterTimes rather than as ask or tell.
  class PhaseTimer {
   public:
    PhaseTimer(Emitter& emitter, double EmitterTimes::*phase)
        : emitter_(emitter), phase_(phase), start_(std::chrono::steady_clock::now()) {}
    ~PhaseTimer();
    PhaseTimer(const PhaseTimer&) = delete;
    PhaseTimer& operator=(const PhaseTimer&) = delete;

   private:
    Emitter& emitter_;
    double EmitterTimes::*phase_;
    std::chrono::steady_clock::time_point start_;
  };
  //   { const NoveltyTimer timer(*this); novelty_.add(...); scores = novelty_.score(...); }
  struct NoveltyTimer : PhaseTimer {
    explicit NoveltyTimer(Emitter& emitter) : PhaseTimer(emitter, &EmitterTimes::novelty_s) {}
  };
  // Calls the keepalive if a second has passed since the last call (the caller's thread).
  void keepalive();

  struct TrainingTimer : PhaseTimer {
    explicit TrainingTimer(Emitter& emitter) : PhaseTimer(emitter, &EmitterTimes::training_s) {}
  };

 private:
  std::function<void()> keepalive_;
  std::chrono::steady_clock::time_point last_keepalive_{};
  EmitterTimes times_;
  double phases_in_call_ = 0;  // PhaseTimer seconds inside the ask() or tell() running now
};

}  // namespace qdfleet
