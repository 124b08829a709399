// What a run tells the world while the master's loop runs it: the progress line on stderr,
// the STATUS message for the bus, metrics.csv, rate-limited warnings, the counters of
// rejected messages and traffic, and at the end the summary and its JSON line. The master
// calls it on its io thread; it never touches the bus itself.
#pragma once

#include "master/run/parent_announcer.h"

#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>

#include "common/durable_file.h"
#include "common/progress.h"
#include "master/archive/metrics.h"
#include "master/emitters/emitter.h"
#include "master/run/experiment.h"
#include "master/run/scheduler.h"
#include "qdwire/master_status_t.hpp"

namespace qdfleet {

// Where the loop's time went, for a per-evaluation breakdown (deploy/bench.sh). The master
// counts its own; the evaluation threads' are known only in its process (qd-run).
struct LoopTimes {
  double master_busy_s = 0;      // handling requests and results, everything they lead to
  double master_dispatch_s = 0;  // ... of it, writing and publishing units
  double master_outputs_s = 0;   // ... of it, metrics rows and checkpoints
  double worker_variation_s = std::numeric_limits<double>::quiet_NaN();   // rebuilding genotypes
  double worker_evaluation_s = std::numeric_limits<double>::quiet_NaN();  // the task's evaluator
  // Of both, the master's own thread's (qd-run's, for a task whose units it evaluates too).
  double master_evaluating_s = std::numeric_limits<double>::quiet_NaN();
};

struct MasterOptions {
  std::string out_dir;  // metrics.csv and checkpoint.pb go here; must exist ("" for none)
  bool quiet = false;   // no progress line or warnings on stderr
  // The final STATUS is sent again this many times, this far apart, before the master
  // returns (workers that missed one must still learn that the run ended).
  int final_status_repeats = 4;
  double final_status_period_s = 0.25;
  // No worker heard for this long: a warning on stderr and in STATUS.
  double no_worker_warning_s = 10.0;
  // metrics.csv or checkpoint.pb refused for this long (disk full, I/O errors): the run
  // stops with its last checkpoint (exit code 1). Shorter refusals are retried.
  double output_retry_s = 30.0;
  // On a udpm bus, send each worker its units on its own address (master/run/fleet_routes.h);
  // off: everything on the shared group, where lcm-logger records the whole run.
  bool own_addresses = true;
  std::chrono::steady_clock::time_point process_start = std::chrono::steady_clock::now();
  // Fills in the worker_* times of evaluation threads in this process (qd-run), if any.
  std::function<void(LoopTimes&)> local_worker_times;
};

// Policy-gradient children computed over the fleet (FleetVariation).
struct VariationCounts {
  uint64_t by_workers = 0;   // children taken from workers
  uint64_t by_master = 0;    // children the master computed itself
  uint64_t taken_over = 0;   // ... of them, of the workers' share (their lease ran out)
  uint64_t units = 0;        // variation units sent (resends included)
  uint64_t stale = 0;        // answers from workers that lacked learner chunks
  uint64_t republished = 0;  // learner chunks published again for them
  double seconds = 0;        // wall time from publishing the learners to the last child in
};

// PBT agents trained over the fleet (FleetTraining).
struct TrainingCounts {
  uint64_t by_workers = 0;   // agents whose trained learner came from a worker
  uint64_t by_master = 0;    // agents the master trained itself
  uint64_t taken_over = 0;   // ... of them, of the workers' share (their lease ran out)
  uint64_t units = 0;        // train units sent (resends included)
  uint64_t stale = 0;        // answers from workers that lacked a learner or buffer
  uint64_t bytes_sent = 0;   // learners, buffers and transitions sent to the workers
  uint64_t buffers_whole = 0;    // units whose buffer went whole
  uint64_t buffers_updated = 0;  // ... or as the transitions added to one the worker held
  double seconds = 0;        // wall time from the first unit to the last trained agent
};

struct RunSummary {
  uint64_t evaluations = 0;
  uint64_t paper_evaluations = 0;  // as the algorithm's paper counts them
  uint64_t environment_steps = 0;  // control steps of the episodes counted
  uint64_t generations = 0;
  double wall_s = 0;
  double setup_s = 0;
  double eval_per_s = 0;
  Metrics metrics;
  bool completed = false;
  std::string error;                         // why the run failed ("" unless it did)
  uint64_t units_reissued = 0;
  uint64_t units_reissued_worker_lost = 0;    // taken back from workers that went silent
  uint64_t units_reissued_lease_expired = 0;  // their lease ran out
  uint64_t units_backed_up = 0;               // backup copies of late units (scheduler.h)
  uint64_t workers_lost = 0;                  // forgotten after worker_timeout_s of silence
  uint64_t results_duplicate = 0;
  uint64_t quarantined = 0;                  // candidates never evaluated
  double work_bytes_per_eval = 0;            // master -> workers, this epoch
  double result_bytes_per_eval = 0;          // workers -> master, this epoch
  uint64_t results_via_reply_address = 0;    // of the results decoded, those heard on the master's own address
  ParentCounts parents;                       // parents by reference (parent_announcer.h)
  EmitterTimes emitter_times;                // master time in the emitter, this process
  LoopTimes loop_times;                      // this epoch
  VariationCounts variation;                 // policy-gradient children over the fleet
  TrainingCounts training;                   // PBT agents trained over the fleet
  std::map<std::string, uint64_t> rejected;  // messages dropped, by reason
};

// One JSON object on one line, with the keys promised in the README.
std::string summary_json(const RunSummary& summary);

class RunReporter {
 public:
  // Reads the experiment and the scheduler it is given (both outlive it).
  RunReporter(const Experiment& experiment, const Scheduler& scheduler, MasterOptions options);

  // Creates out_dir/metrics.csv (nothing without out_dir); a resumed run keeps the rows up to
  // its checkpoint, since later ones are recomputed identically (the file is rewritten
  // atomically). Starts the counters of this epoch at `now` (seconds of the master's clock).
  // Throws OutputError when the file cannot be written.
  void start(double now);
  // The first unit went out at `now`: the rates count from there.
  void loop_started(double now) { last_progress_time_ = now; }
  // A dropped message, counted by reason and logged (rate-limited).
  void reject(const std::string& reason);
  // A warning on stderr, at most one per key every few seconds.
  void warn(const std::string& key, const std::string& message);
  // Messages the transport dropped for a missing or wrong HMAC tag, as it counts them.
  void transport_rejects(uint64_t auth_rejected, const std::string& last_channel);
  // Encoded bytes of a work unit published (re-issues included) and of a result accepted.
  void sent_work(size_t bytes) { work_bytes_ += bytes; }
  void accepted_result(size_t bytes) { result_bytes_ += bytes; }
  // A result decoded from the master's own address (fleet_routes.h).
  void heard_on_reply_address() { ++results_via_reply_address_; }

  // A generation is complete: new metrics and a row queued for metrics.csv. `loop_s` is the
  // optimisation-loop time of all epochs so far.
  void generation_done(double loop_s);
  // Writes the queued rows of metrics.csv; false when the disk refused some (kept queued
  // for the next call; metrics_error() says why). True without out_dir.
  bool write_metrics();
  const std::string& metrics_error() const { return metrics_csv_.error(); }
  // Updates the recent rate and prints the progress line (unless quiet).
  void progress(double now);
  // The STATUS message of the run now; `state` is one of master_status_t's STATE_*.
  qdwire::master_status_t status(int64_t run_id, int8_t state) const;
  // Conditions the master sees wrong (in STATUS and on stderr while they last).
  ActiveWarnings& warnings() { return warnings_; }
  // Ends the progress line.
  void finish();

  // `loop_s_this_epoch`: optimisation-loop seconds of this process.
  RunSummary summary(double loop_s_this_epoch, bool completed, const std::string& error) const;
  const Metrics& metrics() const { return metrics_; }
  const std::map<std::string, uint64_t>& rejected() const { return rejected_; }

 private:
  // bytes / evaluations of this epoch (0 before the first).
  double per_evaluation(uint64_t bytes) const;
  double wall_seconds() const;

  const Experiment& experiment_;
  const Scheduler& scheduler_;
  MasterOptions options_;
  Metrics metrics_;
  std::map<std::string, uint64_t> rejected_;
  RateLimitedLog log_;
  ActiveWarnings warnings_;
  ProgressLine progress_;
  AppendFile metrics_csv_;
  uint64_t evaluations_at_start_ = 0;
  uint64_t work_bytes_ = 0;    // this epoch
  uint64_t results_via_reply_address_ = 0;
  uint64_t result_bytes_ = 0;  // this epoch
  double last_progress_time_ = 0;
  uint64_t last_progress_evals_ = 0;
  uint64_t last_progress_steps_ = 0;
  double recent_rate_ = 0;
  double recent_step_rate_ = 0;
};

}  // namespace qdfleet
