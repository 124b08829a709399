// The master: runs one Experiment over the fleet. Every generation it asks the emitter for
// candidates, splits them into work units, hands units to workers that have credit, checks
// and collects the results, and, once the whole generation is back, tells the emitter
// (which inserts into the archive). Generation-synchronous: the archive after N
// generations does not depend on how many workers there were or which of them failed.
// In asynchronous mode (scheduler.mode) several batches are out at once and each unit is
// told to the emitter as it returns.
//
// This class is the event loop; what the run reports (progress, STATUS, metrics.csv, the
// summary) is the RunReporter's, and the unit format is common/wire/work_unit.h's.
// Everything runs on the io_context's thread; there are no locks.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>

#include "common/clock.h"
#include "common/wire/transport.h"
#include "common/wire/work_unit.h"
#include "master/emitters/emitter_capabilities.h"
#include "master/run/batches_in_flight.h"
#include "master/run/experiment.h"
#include "master/run/fleet_routes.h"
#include "master/run/fleet_training.h"
#include "master/run/fleet_variation.h"
#include "master/run/parent_announcer.h"
#include "master/run/run_outputs.h"
#include "master/run/run_reporter.h"
#include "master/run/scheduler.h"
#include "master/run/trajectory_assembly.h"
#include "master/run/worker_roster.h"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {

// The exit code of a run stopped because metrics.csv or checkpoint.pb could not be written.
constexpr int kExitOutputFailed = 1;

class Master {
 public:
  Master(boost::asio::io_context& io, LcmBus& bus, Experiment& experiment, MasterOptions options);

  // Subscribes, starts the timers and the first generation. Throws std::runtime_error when
  // the output files cannot be created.
  void start();
  // Writes a checkpoint of the last completed generation and finishes with
  // exit code 128 + signal (SIGINT/SIGTERM).
  void interrupt(int signal_number);
  // Called once, on the io thread, when the run ends: 0 = budget reached, 128 + signal,
  // kExitOutputFailed (summary().error says why).
  std::function<void(int exit_code)> on_finished;

  RunSummary summary();
  int64_t run_id() const { return run_id_; }
  const std::map<std::string, uint64_t>& rejected() const { return reporter_.rejected(); }

 private:
  // Requests on `bus` (via_reply: the master's own address).
  void subscribe_requests(LcmBus& bus, bool via_reply);
  void on_request(const qdwire::work_request_t& req, bool via_reply);
  void on_heartbeat(const qdwire::worker_heartbeat_t& hb);
  // An undecodable heartbeat: perhaps a signed one, which this master cannot check.
  void on_malformed_heartbeat(const uint8_t* data, size_t size);
  // The run a worker's last_seq_received counts units of, for the scheduler and the routes:
  // 0 (none of this run's) when they are of another epoch, since a resumed master keeps its
  // run id and numbers its units from 1 again.
  int64_t sequence_run(int64_t run_id, int32_t epoch) const;
  // A worker's report of its own address and last unit received (FleetRoutes::heard).
  void heard_route(const std::string& worker, const std::string& address, int64_t run_id, int64_t last_seq);
  // Results, trajectory chunks and variation results, on `bus`: the shared one or the reply
  // bus (via_reply: a worker's answer heard there confirms its reply route).
  void subscribe_answers(LcmBus& bus, bool via_reply);
  // Hears answers and requests on the master's own address and has units name it (udpm,
  // own addresses).
  void open_reply_bus();
  // `size`: its encoded length.
  void on_result(const qdwire::eval_result_t& r, size_t size, bool via_reply);
  // The messages both buses dropped for a missing or wrong HMAC tag, to the reporter.
  void report_transport_rejects();
  void on_trajectory(const qdwire::trajectory_chunk_t& c, size_t size, bool via_reply);
  // Takes the OK result `r` of a unit in flight (with its trajectories when asked for).
  void accept_result(const qdwire::eval_result_t& r, size_t bytes, std::vector<Trajectory> trajectories);
  // accept_result() for a unit whose result and trajectory chunks are all in, if they are.
  void accept_if_whole(int64_t unit_id);
  // Whether the units of batch `index` ask the workers for trajectories.
  bool records_trajectories(uint64_t index) const;
  // Another master's STATUS on this prefix.
  void on_status(const qdwire::master_status_t& s);
  // Asks for batches until the mode's number is in flight (1 when synchronous).
  void refill();
  void new_batch(uint64_t budget);
  // The rest of new_batch once the batch's candidates are all known (its policy-gradient
  // children computed over the fleet, when they are).
  void issue_batch(uint64_t index, uint64_t budget);
  // `count` candidates of batch `index` are back (or given up on).
  void candidates_back(uint64_t index, int count);
  void complete_batch(uint64_t index);
  // The rest of a generation, once the emitter was told (and its agents trained).
  void end_generation();
  // Accounts for units the scheduler gave up on; true when there were any.
  bool drop_quarantined();
  void dispatch();
  // Sets backup_timer_ for the scheduler's next backup copy (scheduler.h).
  void arm_backup_timer();
  void tick();
  void finish(int exit_code);
  // The last writes of metrics.csv and checkpoint.pb (retried for a completed run), then
  // the final STATUS and on_finished.
  void close_outputs(int exit_code);
  // Publishes the final STATUS `repeats` more times, then calls on_finished.
  void announce_end(int repeats, int exit_code);
  void publish_status();
  // Writes the queued metrics.csv rows, then the checkpoint if one is due (`snapshot`, or
  // the state now); false (and a warning while it lasts) when the disk refused either, which
  // stays due.
  bool write_outputs(std::optional<checkpoint::Checkpoint> snapshot = std::nullopt);
  // The run's state now, its loop time included, as a checkpoint holds it.
  checkpoint::Checkpoint checkpoint_now();
  // Most candidates per unit for a batch of `candidates` (bytes aside).
  int unit_count_limit(int candidates) const;
  double now() const;
  double loop_seconds() const;
  LoopTimes loop_times() const;  // the tallies so far
  // While one lives the master runs an emitter call and hears nothing: that time is not
  // counted against the workers (Scheduler::not_listening_for).
  class NotListening {
   public:
    explicit NotListening(Master& master) : master_(master), start_(master.now()) {}
    ~NotListening();
    NotListening(const NotListening&) = delete;
    NotListening& operator=(const NotListening&) = delete;

   private:
    Master& master_;
    double start_;
  };

  boost::asio::io_context& io_;
  LcmBus& bus_;
  Experiment& experiment_;
  MasterOptions options_;
  Channels channels_;
  int64_t run_id_;
  Scheduler scheduler_;
  FleetRoutes routes_;
  std::unique_ptr<LcmBus> reply_bus_;  // the master's own address, when the workers answer there
  RunReporter reporter_;
  WorkerRoster roster_;  // the workers' processes and tasks, other masters
  RunOutputs outputs_;   // metrics.csv and checkpoint.pb, retried while refused
  WorkUnitWriter writer_;
  // Whether units name their parents (parent_references_on).
  bool parent_refs_;
  UnitCost unit_cost_;
  // Policy-gradient children over the fleet (scheduler.policy_gradients_on_workers).
  std::unique_ptr<FleetVariation> variation_;
  // PBT agents trained over the fleet (scheduler.agents_on_workers).
  std::unique_ptr<FleetTraining> training_;
  // The emitter's work that the master spreads over the fleet (null: none, or kept by it).
  DefersPolicyGradients* deferred_children_ = nullptr;
  DefersTraining* deferred_training_ = nullptr;
  bool ending_mid_training_ = false;  // finish() completes a generation's training itself
  // Parents by reference (scheduler.parent_references).
  std::unique_ptr<ParentAnnouncer> parents_;
  // Per worker: the announcements published before it was first heard (it has none of them).
  std::unordered_map<std::string, uint64_t> parents_heard_from_;
  // Units' trajectories being put together, when the emitter wants them.
  std::unique_ptr<TrajectoryAssembly> trajectories_;
  boost::asio::steady_timer tick_timer_;
  boost::asio::steady_timer backup_timer_;  // wakes dispatch() when a backup copy falls due
  double backup_due_ = HUGE_VAL;             // what backup_timer_ is set for
  std::chrono::steady_clock::time_point clock_zero_;
  double loop_start_ = 0;  // now() when this process's loop began (first unit sent)
  double loop_base_ = 0;   // loop seconds of earlier epochs
  // This epoch's time in the handlers of requests and results, in dispatch() and in outputs.
  TimeTally busy_, dispatching_, writing_outputs_;
  // Their values when the loop ended: the last writes come after it, outside its time.
  LoopTimes loop_times_at_finish_;

  bool async_ = false;
  BatchesInFlight batches_;
  uint64_t next_batch_ = 0;

  double next_progress_ = 0, next_status_ = 0;
  int8_t state_ = qdwire::master_status_t::STATE_RUNNING;
  bool give_up_ = false;  // a signal during the last writes: no more retries
  std::string failure_;   // why the run failed, for the summary
  bool loop_started_ = false;
  bool finished_ = false;
  double finish_time_ = 0;
};

}  // namespace qdfleet
