// The emitter half of an algorithm: ask() proposes candidates, tell() takes their
// evaluations. It knows nothing of LCM or workers: the master is its scoring function.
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

class PolicyGradientWork;  // master/emitters/policy_gradient.h
class TrainingWork;        // common/learning/training_work.h

// The evaluations of a CandidateBatch, column i = candidate i.
struct Evaluations {
  Eigen::VectorXd fitness;      // n
  Eigen::MatrixXd descriptors;  // descriptor_dim x n
  std::vector<uint8_t> valid;   // n; 0 = invalid (dead, failed, quarantined, ...)
  // n when the batch asked for trajectories (Emitter::wants_trajectories and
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
// written: the state, then the file's bytes), and its attachments (save_attachments: held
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
  // Whether tell() needs evaluations' trajectories (the deep-RL emitters): the master then
  // asks the workers for those of every batch that wants them (trajectories_wanted).
  virtual bool wants_trajectories() const { return false; }
  // Opaque state for checkpoints; empty when the emitter is stateless.
  virtual std::string save_state() const { return {}; }
  // Throws ConfigError on a state it cannot read.
  virtual void load_state(const std::string& /*state*/) {}
  // State too large for a checkpoint's message, which protobuf limits to 2 GiB (PBT's
  // replay buffers): byte strings the checkpoint keeps beside it, in order. None by default.
  virtual std::vector<std::string> save_attachments() const { return {}; }
  // The attachments saved with the state, given after load_state (always, none included).
  // Throws ConfigError when they do not belong to it; the default takes none.
  virtual void load_attachments(const std::vector<std::string_view>& attachments);

  // Policy-gradient children (PGA-ME, QD-PG): deferred, ask() leaves them to the caller
  // (take_policy_gradient_work(); its batch holds each child's parent in the child's place
  // until PolicyGradientWork::write_children() puts them in). The master defers them to
  // spread them over the workers (scheduler.policy_gradients_on_workers).
  void defer_policy_gradients(bool defer) { defer_policy_gradients_ = defer; }
  // The work the last ask() left, if any (once).
  std::shared_ptr<PolicyGradientWork> take_policy_gradient_work() { return std::move(policy_gradient_work_); }

  // Agent training (PBT, PBT-ME): deferred, tell() leaves it to the caller, who must finish
  // it (TrainingWork::apply()) before the next ask() or save_state(). The master defers it
  // to spread it over the workers (scheduler.agents_on_workers). Returns whether this
  // emitter trains agents (false: nothing is deferred).
  virtual bool defer_training(bool /*defer*/) { return false; }
  // The training the last tell() left, if any (once).
  std::shared_ptr<TrainingWork> take_training_work() { return std::move(training_work_); }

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

  // How an emitter hands its policy-gradient children over: null when it computes them itself.
  std::function<void(std::shared_ptr<PolicyGradientWork>)> policy_gradient_deferral() {
    if (!defer_policy_gradients_) return {};
    return [this](std::shared_ptr<PolicyGradientWork> w) { policy_gradient_work_ = std::move(w); };
  }

  // How an emitter that defers its training hands it over (take_training_work()).
  void leave_training(std::shared_ptr<TrainingWork> work) { training_work_ = std::move(work); }

  struct TrainingTimer : PhaseTimer {
    explicit TrainingTimer(Emitter& emitter) : PhaseTimer(emitter, &EmitterTimes::training_s) {}
  };

 private:
  std::function<void()> keepalive_;
  bool defer_policy_gradients_ = false;
  std::shared_ptr<PolicyGradientWork> policy_gradient_work_;
  std::shared_ptr<TrainingWork> training_work_;
  std::chrono::steady_clock::time_point last_keepalive_{};
  EmitterTimes times_;
  double phases_in_call_ = 0;  // PhaseTimer seconds inside the ask() or tell() running now
};

}  // namespace qdfleet
