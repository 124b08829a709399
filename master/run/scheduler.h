// Work units, leases and the worker registry: which unit is queued, which worker holds it
// until when, and how many more each worker may take. Pure bookkeeping (no LCM, no clock of
// its own: callers pass `now` in seconds), so every rule is unit-testable.
//
// Flow control is pull-based: a worker reports (free_slots, last_seq_received); the
// scheduler grants free_slots - (last seq sent to it - last_seq_received) more units.
//
// Recovery in round-trip time (MapReduce's backup tasks): once nothing is queued, a unit
// whose every copy has been out longer than the backup delay, max(backup_floor_s,
// backup_factor x the 90th percentile of recent round trips), has its copies presumed lost
// (they stop holding their workers' credit) and goes again to backup_copies workers with
// credit, or to the head of the queue when none has any. Every copy of a unit gives the same
// result and any answer to an open unit is taken, the first winning, so a lost unit or
// result costs a few round trips at a generation's tail instead of a lease, and an idle fleet
// never waits on one worker. A late answer's round trip counts from its own copy, so a
// slowing fleet raises the delay instead of backing up every unit; and after a unit's
// first five rounds each further one waits twice as long as its last (at most the lease).
// Without both, an overloaded fleet, whose answers are late rather than lost, was measured
// sending 480 copies of each unit: copies add load that makes more answers late.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace qdfleet {

struct UnitSpan {
  int64_t unit_id = 0;
  int first = 0;  // index of the first candidate in its generation
  int count = 0;
};

struct Assignment {
  std::string worker_id;
  UnitSpan unit;
  int64_t worker_seq = 0;  // per-worker sequence number to put on the wire
};

struct SchedulerOptions {
  double lease_floor_s = 2.0;
  double lease_factor = 10.0;
  double worker_timeout_s = 4.0;
  // A unit whose worker failed on it, or died after acknowledging it, this many times is
  // quarantined. Expired leases of live workers (lost messages, slow machines) and deaths
  // of workers that never acknowledged the unit do not count.
  int max_attempts = 3;
  double backup_floor_s = 0.002;
  double backup_factor = 2.0;
  // Fresh copies a late unit gets each time (to distinct workers with credit).
  int backup_copies = 2;
};

class Scheduler {
 public:
  explicit Scheduler(SchedulerOptions options, int64_t run_id);

  // Queues the units of a new batch (in order), behind any still queued.
  void enqueue(const std::vector<UnitSpan>& units);

  // A heartbeat or request from a worker. `threads` < 0 leaves the known value.
  void on_credit(const std::string& worker_id, int64_t run_id, int free_slots,
                 int64_t last_seq_received, int threads, double now);
  // Any valid message from the worker proves it alive.
  void on_seen(const std::string& worker_id, double now);
  // Whether the worker can evaluate the run's task, as its heartbeats say (a worker not yet
  // heard is taken to). One that cannot gets no unit and counts no threads, but is alive.
  void set_serves_task(const std::string& worker_id, bool serves);
  // Live workers that cannot evaluate the run's task.
  int workers_without_task() const;

  // Queued units matched to workers with credit, round-robin over workers; then, once the
  // queue is empty, backup copies of late units to workers with credit left.
  std::vector<Assignment> assign(double now);

  enum class Outcome { kAccepted, kDuplicate, kUnknown };
  // A result for unit_id. The first one for a live unit wins, whoever sent it. It frees the
  // slot the unit held in the worker's last report (the report after it may be lost).
  Outcome on_result(int64_t unit_id, const std::string& worker_id, double eval_seconds,
                    double now);
  // A worker could not evaluate the unit: its copy is dropped and one attempt spent; the
  // unit goes back to the queue unless another copy is still out. The failure of a copy
  // whose lease expired, or that a backup round presumed lost, spends an attempt too (once).
  void on_failure(int64_t unit_id, const std::string& worker_id);

  // Drops copies whose lease expired and forgets silent workers (their copies are dropped
  // at once; one attempt spent when the worker had acknowledged the unit); a unit left
  // without copies is re-queued. Returns the number of units re-queued.
  int expire(double now);
  // The worker's process was replaced by another of the same id (a supervisor restarted
  // it): the old one is lost as if it had gone silent. Returns the units re-queued.
  int on_restart(const std::string& worker_id);

  // The master could not listen for `seconds` (a long emitter call on its thread): what the
  // workers sent meanwhile waits unread, so their silence and the leases' clocks are moved
  // on by that much rather than counted against them.
  void not_listening_for(double seconds);

  // Units that ran out of attempts since the last call; they are no longer open, and the
  // caller decides what their candidates become.
  std::vector<UnitSpan> take_quarantined();

  // Whether unit_id is queued or leased (not yet answered or given up on).
  bool is_open(int64_t unit_id) const { return open_units_.count(unit_id) > 0; }
  int queued() const { return static_cast<int>(queue_.size()); }
  int in_flight() const { return static_cast<int>(leases_.size()); }  // units with a copy out
  bool generation_done() const { return queue_.empty() && leases_.empty() && open_units_.empty(); }
  int workers_alive() const { return static_cast<int>(workers_.size()); }
  int total_threads() const;
  // The live workers and their threads, in id order.
  std::vector<std::pair<std::string, int>> live_workers() const;
  uint64_t reissued() const { return reissued_; }
  // Of those: units taken back from workers forgotten for silence, units whose lease ran out.
  uint64_t reissued_worker_lost() const { return reissued_worker_lost_; }
  uint64_t reissued_lease_expired() const { return reissued_lease_expired_; }
  // Workers forgotten after worker_timeout_s of silence.
  uint64_t workers_lost() const { return workers_lost_; }
  uint64_t duplicates() const { return duplicates_; }
  uint64_t unknown() const { return unknown_; }
  uint64_t quarantined() const { return quarantined_count_; }
  // Backup copies sent (units sent again before their lease ran out).
  uint64_t backups() const { return backups_; }
  double lease_seconds() const;
  // How long every copy of a unit is out before its first backup copies go (the lease until
  // a round trip has been measured).
  double backup_delay() const;
  // When the next backup copy falls due if nothing changes (+inf: none is pending), so the
  // caller can be there on time instead of at its next periodic check.
  double next_backup_due() const;

 private:
  struct WorkerState {
    int free_slots = 0;
    int64_t last_seq_received = 0;
    int64_t reported_seq = 0;  // last_seq_received as its last report said
    int64_t last_seq_sent = 0;
    int threads = 1;
    double last_seen = 0;
    bool serves_task = true;
    int available() const;
  };
  struct Lease {  // one copy of a unit, out at one worker
    std::string worker_id;
    double deadline = 0;
    int64_t worker_seq = 0;
    double sent = 0;
  };
  // When the latest of a unit's copies went out.
  static double newest_sent(const std::vector<Lease>& copies);
  // Forgets `worker` and drops its copies: units left without a copy go to `lost` (with
  // whether it had acknowledged them), those it had acknowledged with other copies still out
  // to `poisoned`.
  void drop_worker(std::map<std::string, WorkerState>::iterator worker, std::vector<std::pair<int64_t, bool>>& lost,
                   std::vector<int64_t>& poisoned);
  // Re-queues `lost` (from drop_worker) at the front, spending an attempt of those the
  // worker had acknowledged; returns how many went back (not quarantined).
  int requeue_lost(std::vector<std::pair<int64_t, bool>>& lost);
  // Sends a copy of unit_id to worker `id`.
  void send_copy(int64_t unit_id, const std::string& id, double now, std::vector<Assignment>& out);
  // The units whose every copy is older than the backup delay, oldest first; their copies
  // stop holding their workers' credit.
  std::vector<int64_t> late_units(double now);
  // Moves the unit's copies out of leases_ into presumed_lost_.
  void presume_lost(int64_t unit_id);
  // Fresh copies of `late` units, while workers in `order` have credit.
  void back_up(double now, const std::vector<int64_t>& late, const std::vector<std::string>& order,
               std::vector<Assignment>& out);
  // One attempt of an open unit spent; false when that was its last (it is quarantined).
  bool spend_attempt(int64_t unit_id);
  void record_round_trip(double seconds);
  // The holder of `lease` has certainly received it (it answered) or will never answer
  // for it (lease expired): either way it is no longer in transit. Without this, credits
  // lost with their messages, or skewed by a hostile unit, could starve a worker forever.
  void settle_transit(const Lease& lease);
  struct OpenUnit {
    UnitSpan span;
    int attempts = 0;
    int backup_rounds = 0;
  };
  // How long the copies of `unit` are out before its next backup round.
  double backup_delay(const OpenUnit& unit) const;
  // Puts an open unit back at the head of the queue; `failed` spends one of its attempts.
  // False if the unit is no longer open or ran out of attempts (quarantined).
  bool requeue_front(int64_t unit_id, bool failed);

  SchedulerOptions options_;
  int64_t run_id_;
  std::map<std::string, WorkerState> workers_;  // ordered: deterministic round-robin
  std::string last_assigned_;
  std::deque<int64_t> queue_;
  std::unordered_map<int64_t, OpenUnit> open_units_;  // queued or leased, not yet done
  std::unordered_map<int64_t, std::vector<Lease>> leases_;  // the copies out, by unit
  // Copies a backup round presumed lost, by unit until it is done: a late answer's round trip.
  std::unordered_map<int64_t, std::vector<Lease>> presumed_lost_;
  // The workers whose copy of a unit expired, by unit until it is done: a late failure
  // report (a hung evaluation given up) from one of them still spends an attempt.
  std::unordered_map<int64_t, std::vector<std::string>> expired_copies_;
  // Takes worker_id's copy of unit_id out of presumed_lost_ or expired_copies_; false when
  // it has none there.
  bool take_dropped_copy(int64_t unit_id, const std::string& worker_id);
  int64_t last_unit_id_ = 0;
  double mean_unit_seconds_ = 0;
  uint64_t results_seen_ = 0;
  std::vector<double> round_trips_;  // the most recent, a ring of kRoundTrips
  size_t next_round_trip_ = 0;
  double round_trip_p90_ = -1;       // < 0 until one is measured
  std::vector<UnitSpan> quarantined_;
  uint64_t reissued_ = 0, duplicates_ = 0, unknown_ = 0, quarantined_count_ = 0, backups_ = 0;
  uint64_t reissued_worker_lost_ = 0, reissued_lease_expired_ = 0, workers_lost_ = 0;
};

}  // namespace qdfleet
