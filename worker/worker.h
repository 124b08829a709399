// A stateless evaluation worker: announces itself with heartbeats, pulls work units by
// reporting free slots, evaluates them on a pool of threads (one Evaluator per thread) and
// publishes the results. It can join or leave a run at any time and serves any run.
// For a run that computes its policy-gradient children on the workers it also keeps a
// replica of the learners (LearnerReplica) and computes the children of the variation
// units it is sent, ahead of its evaluations; for a run that trains its PBT agents on the
// workers it hosts agents (AgentHost) and trains those of the train units it is sent.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <condition_variable>
#include <deque>
#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/progress.h"
#include "common/wire/transport.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/agent_blob_t.hpp"
#include "qdwire/train_unit_t.hpp"
#include "qdwire/variation_unit_t.hpp"
#include "worker/evaluation_handler.h"
#include "worker/master_watch.h"
#include "worker/parent_handler.h"
#include "worker/reply_buses.h"
#include "worker/training_handler.h"
#include "worker/unit_watchdog.h"
#include "worker/variation_handler.h"

namespace qdfleet {

struct WorkerOptions {
  std::string id;               // unique on the bus; default: host-pid
  int threads = 1;              // pool threads (evaluating units)
  int slots_per_thread = 2;     // units held per thread (one running, one queued)
  double heartbeat_period_s = 1.0;
  std::string channel_prefix = "QD";
  bool exit_on_done = false;    // call on_done when the master announces a completed run
  double no_master_warning_s = 10.0;  // no STATUS on its prefix for this long: a warning
  bool quiet = false;
  // Benchmarks of the master and the network: answer every unit at once with the
  // NullEvaluator's pseudo-results instead of running the task.
  bool null_evaluator = false;
  // With it: the pseudo-result of each candidate's recipe (common/wire/work_unit.h
  // recipe_identity), without rebuilding the candidate or holding its parents, so that a
  // benchmark measures the master and the network alone.
  bool null_recipes = false;
  // Also hear its units on an address of its own (common/wire/own_address.h) on a udpm bus,
  // so that it does not receive the whole fleet's work, and send its results and requests to
  // the reply address units name (the master's own), so that no other worker receives
  // them (heartbeats stay on the shared group); off: the shared group only.
  bool own_address = true;
  // The most bytes of parent genotypes it keeps (parent_cache.h).
  size_t parent_cache_bytes = size_t{1} << 30;
  // The most bytes of agents' learners and buffers it keeps for PBT runs (agent_host.h).
  size_t agent_cache_bytes = size_t{2} << 30;
  // How long a unit waits for the parents it names before the worker gives up on it.
  double parent_wait_s = 5.0;
  // A unit still being evaluated after this long means a hung task (a plugin's endless
  // loop): the worker cannot stop the thread, so it calls on_hung, whose default ends the
  // process with exit code 3 for its supervisor to restart it (the master counts the unit's
  // attempt and sends it elsewhere). 0: never.
  double unit_timeout_s = 600.0;
  // How long an idle pool thread polls for the next unit before it sleeps (0: it sleeps at
  // once): waking a sleeping thread costs tens of microseconds, a whole unit of a cheap task.
  int spin_us = 0;
  // Whether the io thread also evaluates, in evaluate_queued() (qd-run's master thread
  // between its handlers, for tasks that cannot hang): it counts as one of the worker's
  // threads, and `threads` (the pool) may then be 0.
  bool io_thread_evaluates = false;
  // Evaluates on the CUDA back-end (cuda_evaluator.h), and announces only the tasks that have
  // a kernel. The caller checks that a device is usable (cuda_unavailable()).
  bool cuda = false;
};

class Worker {
 public:
  // Threads start in start(); the io thread must run `io`, and must have stopped running it
  // when the Worker is destroyed (the pool posts handlers that hold it). Throws
  // std::invalid_argument on threads < 1 or an empty id.
  Worker(boost::asio::io_context& io, LcmBus& bus, WorkerOptions options);
  ~Worker();  // stops and joins the pool

  void start();
  void stop();
  // Runs one queued unit (of any kind) on the calling thread, the io thread, and returns
  // true; false when none is queued. Only with io_thread_evaluates.
  bool evaluate_queued();
  // Called on the io thread when a master's STATUS says its run completed (only with
  // exit_on_done; an interrupted run is left to be resumed).
  std::function<void()> on_done;
  // Called on the io thread with a description when a unit outlives unit_timeout_s; unset,
  // the worker prints it and ends the process with exit code 3.
  std::function<void(const std::string&)> on_hung;

  const std::string& id() const { return options_.id; }
  // Where it also hears its units ("" when only on the shared bus).
  const std::string& own_address() const { return own_address_; }
  uint64_t units_done() const { return units_done_; }
  uint64_t evaluations_done() const { return evaluation_.evaluations_done(); }
  // Thread-seconds spent rebuilding genotypes (bases, noise, parents) and in the task's
  // evaluator, over all units so far.
  double variation_seconds() const { return evaluation_.variation_seconds(); }
  double evaluation_seconds() const { return evaluation_.evaluation_seconds(); }
  // Of those, the io thread's (io_thread_evaluates), with its hand-offs; read on the io thread.
  double io_thread_seconds() const { return static_cast<double>(io_thread_us_) * 1e-6; }
  // Work units refused as malformed (never evaluated).
  int64_t units_rejected() const { return units_rejected_; }
  // Policy-gradient children computed, and variation units answered as stale (the replica
  // lacked what they needed).
  int64_t children_computed() const { return variation_.children_computed(); }
  int64_t variation_stale() const { return variation_.stale(); }
  // PBT agents trained for train units, and train units answered as stale.
  int64_t agents_trained() const { return training_.agents_trained(); }
  int64_t train_stale() const { return training_.stale(); }
  // Parent announcements refused as malformed, and units given up on for want of parents.
  int64_t parents_rejected() const { return parents_.rejected(); }
  int64_t parents_missing_units() const { return parents_.missing_units(); }
  // Units dropped unanswered because their generation was complete (the master said it no
  // longer has their parents).
  int64_t late_units() const { return evaluation_.late_units(); }
  // Requests for missing parents sent, and the elites they asked for.
  int64_t parent_requests() const { return parents_.requests(); }
  int64_t parents_asked() const { return parents_.asked(); }
  const ParentCache& parent_cache() const { return parents_.cache(); }
  // Bytes of the work units addressed to this worker (its own share of the work traffic;
  // the network's receive counters say what else reached it).
  int64_t work_bytes_received() const { return work_bytes_received_; }
  // Bytes of the parent announcements it heard (every worker needs each parent once).
  int64_t parent_bytes_received() const { return parents_.bytes_received(); }

 private:
  // Units, variation units and parent announcements on `bus` (the shared one, or the
  // worker's own address).
  void subscribe_work(LcmBus& bus);
  void subscribe_variation(LcmBus& bus);
  void subscribe_parents(LcmBus& bus);
  // `size`: the message's encoded length (counted as received).
  void on_work(qdwire::eval_batch_t& unit, size_t size);
  void on_status(const qdwire::master_status_t& status);
  // An undecodable STATUS: perhaps a signed one, which this worker cannot check.
  void on_malformed_status(const uint8_t* data, size_t size);
  void on_learner(const qdwire::learner_chunk_t& chunk);
  void on_variation(qdwire::variation_unit_t& unit);
  void on_agent_piece(const qdwire::agent_blob_t& piece);
  void on_train(qdwire::train_unit_t& unit);
  void on_parents(const qdwire::parent_genotypes_t& m, size_t size);
  // A malformed or refused message: counted as a unit rejected, warned of under `key` as
  // "rejected <what>".
  void refuse(const std::string& key, const std::string& what);
  void thread_main();
  void vary_unit(const qdwire::variation_unit_t& unit);
  void train_unit(const qdwire::train_unit_t& unit);
  // A rate-limited warning on stderr (unless quiet), "worker ID: text"; any thread.
  void log_warning(const std::string& key, const std::string& text);
  void evaluate_unit(const qdwire::eval_batch_t& unit, EvaluatorSlot& slot);
  // missing: parents to ask the master for (work_request_t.missing_parents).
  void send_request(const std::vector<int64_t>& missing = {});
  void send_heartbeat();
  void schedule_heartbeat();
  // While the worker is idle after a unit, repeats its request at 10 ms, 20 ms, ... up to
  // the heartbeat period (io thread): a lost request then costs milliseconds, not a
  // heartbeat, and an idle fleet sends a handful of them.
  void start_idle_requests();
  void schedule_idle_request();
  struct Credit {
    int free_slots;
    int64_t run_id;
    int32_t epoch;
    int64_t last_seq;
    std::string reply_address;  // of the newest unit: where requests go ("" the shared group)
  };
  Credit credit();

  boost::asio::io_context& io_;
  LcmBus& bus_;
  std::string own_address_;
  std::unique_ptr<LcmBus> own_bus_;
  ReplyBuses replies_;  // where its answers go
  WorkerOptions options_;
  Channels channels_;
  std::string host_;
  // Every task it can evaluate (task_key), announced in its heartbeats; the plugins are
  // loaded, and external evaluators registered, before a Worker is made.
  std::vector<std::string> served_tasks_;
  boost::asio::steady_timer heartbeat_timer_;
  boost::asio::steady_timer idle_timer_;
  double idle_backoff_s_ = 0;

  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<qdwire::eval_batch_t> queue_;
  std::atomic<uint64_t> work_posted_{0};  // units of any kind queued so far (spinning threads watch it)
  std::deque<qdwire::variation_unit_t> variation_queue_;  // served first
  std::deque<qdwire::train_unit_t> train_queue_;          // then these
  int running_units_ = 0;
  // On a heartbeat: calls on_hung when a unit has run longer than unit_timeout_s.
  void check_hung_units();
  bool stopping_ = false;
  std::vector<std::thread> pool_;
  EvaluatorSlot io_slot_;  // the io thread's, with io_thread_evaluates
  int64_t io_thread_us_ = 0;
  int evaluating_threads() const { return options_.threads + (options_.io_thread_evaluates ? 1 : 0); }
  bool nothing_queued() const;  // under mutex_
  // Takes the next queued unit (variation, then train, then evaluation units) and runs it on
  // this thread, unlocking `lock` meanwhile.
  void serve_queued(std::unique_lock<std::mutex>& lock, EvaluatorSlot& slot);

  std::atomic<int64_t> units_received_{0};
  int64_t work_bytes_received_ = 0;  // io thread
  std::atomic<int64_t> units_done_{0};
  std::atomic<int64_t> units_rejected_{0};
  std::atomic<int64_t> busy_us_{0};  // all kinds of unit, on all threads
  // One handler per protocol; the Worker queues their units and publishes their answers.
  TrainingHandler training_;
  ParentHandler parents_;
  EvaluationHandler evaluation_;  // the parents of its units from parents_
  VariationHandler variation_;
  std::mutex log_mutex_;  // log_ is shared by the io thread and the pool
  RateLimitedLog log_;
  // What the io thread knows of the masters: the warnings, and the run the master's last
  // STATUS (not done) named, whose parent announcements a worker keeps before its first
  // unit of them arrives.
  MasterWatch masters_;
  UnitWatchdog watchdog_;  // its units started and finished under mutex_, with the queues
  int64_t seq_run_id_ = 0;  // guarded by mutex_, with seq_epoch_ and last_seq_
  int32_t seq_epoch_ = 0;
  std::string request_address_;  // guarded by mutex_: the newest unit's reply address
  int64_t last_seq_ = 0;
  int64_t reported_seq_ = 0;  // last_seq_ as the last request or heartbeat said
};

// "host-pid", the default worker id.
std::string default_worker_id();

}  // namespace qdfleet
