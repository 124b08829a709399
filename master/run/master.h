// The master: runs one Experiment over the fleet. Every generation it asks the emitter for
// candidates, splits them into work units, hands units to workers that have credit, checks
// and collects the results, and, once the whole generation is back, tells the emitter
// (which inserts into the archive). Generation-synchronous: the archive after N
// generations does not depend on how many workers there were or which of them failed.
// In asynchronous mode (scheduler.mode) several batches are out at once and each unit is
// told to the emitter as it returns.
//
// Everything runs on the io_context's thread; there are no locks.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <unordered_map>

#include "common/progress.h"
#include "common/wire/transport.h"
#include "master/archive/metrics.h"
#include "master/run/experiment.h"
#include "master/run/scheduler.h"

namespace qdfleet {

struct MasterOptions {
  std::string out_dir;  // metrics.csv and checkpoint.pb go here; must exist
  bool quiet = false;   // no progress line on stderr
  std::chrono::steady_clock::time_point process_start = std::chrono::steady_clock::now();
};

struct RunSummary {
  uint64_t evaluations = 0;
  uint64_t generations = 0;
  double wall_s = 0;
  double setup_s = 0;
  double eval_per_s = 0;
  Metrics metrics;
  bool completed = false;
  uint64_t units_reissued = 0;
  uint64_t results_duplicate = 0;
  uint64_t quarantined = 0;                  // candidates never evaluated
  double work_bytes_per_eval = 0;            // master -> workers, this epoch
  double result_bytes_per_eval = 0;          // workers -> master, this epoch
  EmitterTimes emitter_times;                // master time in the emitter, this process
  std::map<std::string, uint64_t> rejected;  // messages dropped, by reason
};

// The episode seed of candidate `index` of batch `batch` (the generation, when synchronous).
int64_t episode_seed(uint64_t experiment_seed, uint64_t batch, int index);

// A JSON number with 10 significant digits; null for NaN and infinities.
std::string json_number(double x);

// {"name":count,...} of a map of counters (names are plain text without quotes).
std::string json_counts(const std::map<std::string, uint64_t>& counts);

// One JSON object on one line, with the keys promised in the README.
std::string summary_json(const RunSummary& summary);

class Master {
 public:
  Master(boost::asio::io_context& io, LcmBus& bus, Experiment& experiment, MasterOptions options);

  // Subscribes, starts the timers and the first generation. Throws std::runtime_error when
  // the output files cannot be created.
  void start();
  // Writes a checkpoint of the last completed generation and finishes with
  // exit code 128 + signal (SIGINT/SIGTERM).
  void interrupt(int signal_number);
  // Called once, on the io thread, when the run ends (0 = budget reached).
  std::function<void(int exit_code)> on_finished;

  RunSummary summary();
  int64_t run_id() const { return run_id_; }
  const std::map<std::string, uint64_t>& rejected() const { return rejected_; }

 private:
  void on_request(const uint8_t* data, size_t size);
  void on_heartbeat(const uint8_t* data, size_t size);
  void on_result(const uint8_t* data, size_t size);
  void reject(const std::string& reason);
  // Asks for batches until the mode's number is in flight (1 when synchronous).
  void refill();
  void new_batch(uint64_t budget);
  // `count` candidates of batch `index` are back (or given up on).
  void account(uint64_t index, int count);
  void complete_batch(uint64_t index);
  // Accounts for units the scheduler gave up on.
  void drop_quarantined();
  void dispatch();
  void tick();
  void finish(int exit_code);
  void publish_status(bool done);
  void count_transport_rejects();
  void print_progress();
  // bytes / evaluations of this epoch (0 before the first).
  double per_evaluation(uint64_t bytes) const;
  void open_metrics_csv();
  void append_metrics_row();
  void save_checkpoint();
  // Most candidates per unit for a batch of `candidates` (bytes aside).
  int unit_count_limit(int candidates) const;
  double now() const;
  double loop_seconds() const;

  boost::asio::io_context& io_;
  LcmBus& bus_;
  Experiment& exp_;
  MasterOptions options_;
  Channels channels_;
  int64_t run_id_;
  Scheduler scheduler_;
  std::string task_bytes_;
  boost::asio::steady_timer tick_timer_;
  std::chrono::steady_clock::time_point clock_zero_;
  double loop_start_ = 0;        // now() when this process's loop began (first unit sent)
  double loop_base_ = 0;         // loop seconds of earlier epochs
  uint64_t evaluations_at_start_ = 0;
  uint64_t work_bytes_ = 0;    // encoded work units published this epoch (re-issues included)
  uint64_t result_bytes_ = 0;  // encoded results accepted this epoch

  // Batches in flight: one generation when synchronous, several in asynchronous mode.
  struct Batch {
    CandidateBatch candidates;
    std::vector<int64_t> seeds;
    Evaluations results;
    int remaining = 0;  // candidates not yet back
  };
  struct UnitRef {
    uint64_t batch;
    UnitSpan span;
  };
  bool async_ = false;
  std::map<uint64_t, Batch> batches_;
  std::unordered_map<int64_t, UnitRef> units_;  // units of the batches in flight
  uint64_t next_batch_ = 0;
  uint64_t outstanding_ = 0;  // candidates asked for and not yet back
  int64_t next_unit_id_ = 1;

  Metrics metrics_;
  std::map<std::string, uint64_t> rejected_;
  RateLimitedLog log_;
  ProgressLine progress_;
  double next_progress_ = 0, next_status_ = 0;
  double last_progress_time_ = 0;
  uint64_t last_progress_evals_ = 0;
  double recent_rate_ = 0;
  std::ofstream metrics_csv_;
  double last_csv_flush_ = 0;
  bool loop_started_ = false;
  bool finished_ = false;
  bool completed_ = false;
  double finish_time_ = 0;
};

}  // namespace qdfleet
