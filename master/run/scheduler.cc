#include "master/run/scheduler.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace qdfleet {

namespace {
constexpr size_t kRoundTrips = 64;  // round trips the backup delay's percentile is taken over
// Backup rounds of one unit at the plain backup delay before each further one waits twice as
// long: at 33 % datagram loss a round's two copies both fail about 30 % of the time, so
// five rounds settle all but about 1 in 1,000 lost units without slowing the recovery.
constexpr int kBackupRoundsBeforeBackoff = 5;
}  // namespace

double Scheduler::newest_sent(const std::vector<Lease>& copies) {
  double newest = -HUGE_VAL;
  for (const Lease& c : copies) newest = std::max(newest, c.sent);
  return newest;
}

Scheduler::Scheduler(SchedulerOptions options, int64_t run_id)
    : options_(options), run_id_(run_id) {}

int Scheduler::WorkerState::available() const {
  if (!serves_task) return 0;
  const int64_t in_transit = std::max<int64_t>(0, last_seq_sent - last_seq_received);
  return static_cast<int>(std::max<int64_t>(0, free_slots - in_transit));
}

void Scheduler::enqueue(const std::vector<UnitSpan>& units) {
  if (units.empty()) return;
  for (const UnitSpan& u : units) {
    if (u.unit_id <= last_unit_id_) throw std::logic_error("unit ids must increase");
    last_unit_id_ = u.unit_id;
    open_units_[u.unit_id] = OpenUnit{u, 0};
    queue_.push_back(u.unit_id);
  }
}

void Scheduler::on_seen(const std::string& worker_id, double now) {
  workers_[worker_id].last_seen = now;
}

void Scheduler::set_serves_task(const std::string& worker_id, bool serves) {
  workers_[worker_id].serves_task = serves;
}

int Scheduler::workers_without_task() const {
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.serves_task ? 0 : 1;
  return n;
}

void Scheduler::on_credit(const std::string& worker_id, int64_t run_id, int free_slots,
                          int64_t last_seq_received, int threads, double now) {
  WorkerState& w = workers_[worker_id];
  w.last_seen = now;
  w.free_slots = std::max(0, free_slots);
  // A worker that has not yet received a unit of this run reports another run's sequence.
  if (run_id == run_id_) {
    w.last_seq_received = std::max(w.last_seq_received, last_seq_received);
    w.reported_seq = std::max(w.reported_seq, last_seq_received);
  }
  if (threads > 0) w.threads = threads;
}

void Scheduler::send_copy(int64_t unit_id, const std::string& id, double now, std::vector<Assignment>& out) {
  WorkerState& w = workers_.at(id);
  ++w.last_seq_sent;
  leases_[unit_id].push_back(Lease{id, now + lease_seconds(), w.last_seq_sent, now});
  out.push_back(Assignment{id, open_units_.at(unit_id).span, w.last_seq_sent});
  last_assigned_ = id;
}

std::vector<int64_t> Scheduler::late_units(double now) {
  std::vector<int64_t> late;
  for (const auto& [id, copies] : leases_) {
    if (now - newest_sent(copies) < backup_delay(open_units_.at(id))) continue;
    late.push_back(id);
    // Copies this late are presumed lost: they stop holding their workers' credit, or lost
    // copies in every slot of the fleet would hold back the queue until their leases end.
    for (const Lease& c : copies) settle_transit(c);
  }
  std::sort(late.begin(), late.end());  // the oldest units first
  return late;
}

void Scheduler::presume_lost(int64_t unit_id) {
  const auto lease = leases_.find(unit_id);
  if (lease == leases_.end()) return;
  std::vector<Lease>& lost = presumed_lost_[unit_id];
  lost.insert(lost.end(), lease->second.begin(), lease->second.end());
  leases_.erase(lease);
}

void Scheduler::back_up(double now, const std::vector<int64_t>& late, const std::vector<std::string>& order,
                        std::vector<Assignment>& out) {
  size_t turn = 0;  // round-robin over the workers, as assign()
  for (size_t u = 0; u < late.size(); ++u) {
    const int64_t unit_id = late[u];
    presume_lost(unit_id);  // a late answer is still taken
    // Fresh copies to up to backup_copies distinct workers with credit.
    int sent = 0;
    for (size_t k = 0; k < order.size() && sent < std::max(1, options_.backup_copies); ++k) {
      const std::string& id = order[(turn + k) % order.size()];
      if (workers_.at(id).available() <= 0) continue;
      send_copy(unit_id, id, now, out);
      ++sent;
    }
    turn = (turn + 1) % order.size();
    backups_ += static_cast<uint64_t>(sent);
    if (sent > 0) ++open_units_.at(unit_id).backup_rounds;
    if (sent == 0) {
      // No credit anywhere: this unit and the later ones wait at the head of the queue, to
      // go out as soon as a worker has room.
      for (size_t v = late.size(); v-- > u;) {
        presume_lost(late[v]);
        queue_.push_front(late[v]);
      }
      return;
    }
  }
}

std::vector<Assignment> Scheduler::assign(double now) {
  std::vector<Assignment> out;
  if (workers_.empty() || (queue_.empty() && leases_.empty())) return out;
  const std::vector<int64_t> late = late_units(now);
  // Round-robin starting after the last worker served, so equal workers share evenly.
  std::vector<std::string> order;
  order.reserve(workers_.size());
  auto start = workers_.upper_bound(last_assigned_);
  for (auto it = start; it != workers_.end(); ++it) order.push_back(it->first);
  for (auto it = workers_.begin(); it != start; ++it) order.push_back(it->first);
  bool progress = true;
  while (!queue_.empty() && progress) {
    progress = false;
    for (const std::string& id : order) {
      if (queue_.empty()) break;
      WorkerState& w = workers_[id];
      if (w.available() <= 0) continue;
      const int64_t unit_id = queue_.front();
      queue_.pop_front();
      send_copy(unit_id, id, now, out);
      progress = true;
    }
  }
  if (queue_.empty()) back_up(now, late, order, out);
  return out;
}

Scheduler::Outcome Scheduler::on_result(int64_t unit_id, const std::string& worker_id,
                                        double eval_seconds, double now) {
  const auto open = open_units_.find(unit_id);
  if (open == open_units_.end()) {
    const bool issued = unit_id > 0 && unit_id <= last_unit_id_;
    if (issued) ++duplicates_;
    else ++unknown_;
    return issued ? Outcome::kDuplicate : Outcome::kUnknown;
  }
  on_seen(worker_id, now);
  open_units_.erase(open);
  expired_copies_.erase(unit_id);
  // The round trip of the answer: from the answering worker's newest copy, presumed lost or
  // not. Answers to copies a backup round presumed lost must count, or a fleet slower than
  // its last measurement would never measure itself again and back up every unit (a
  // storm); the newest copy, because a worker sent several copies may be answering any of
  // them, and counting from an older one that was lost would add the backup delay to the
  // round trip, which would lengthen the delay, without end.
  double sent = -HUGE_VAL;
  if (const auto lost = presumed_lost_.find(unit_id); lost != presumed_lost_.end()) {
    for (const Lease& c : lost->second)
      if (c.worker_id == worker_id) sent = std::max(sent, c.sent);
    presumed_lost_.erase(lost);
  }
  if (const auto lease = leases_.find(unit_id); lease != leases_.end()) {
    bool answered = false;
    for (const Lease& c : lease->second) {
      // Every copy is out of transit now: the answer's arrived; the others arrived or never
      // will (a late answer to one is a duplicate), and must not hold their worker's credit.
      settle_transit(c);
      if (c.worker_id != worker_id || answered) continue;
      answered = true;
      const auto w = workers_.find(worker_id);
      if (w != workers_.end() && c.worker_seq <= w->second.reported_seq) ++w->second.free_slots;
      sent = std::max(sent, c.sent);
    }
    leases_.erase(lease);
  }
  if (std::isfinite(sent)) record_round_trip(now - sent);
  // A re-queued copy that nobody has taken yet is no longer needed.
  const auto q = std::find(queue_.begin(), queue_.end(), unit_id);
  if (q != queue_.end()) queue_.erase(q);
  if (eval_seconds >= 0 && eval_seconds < 1e6) {
    ++results_seen_;
    const double alpha = results_seen_ < 10 ? 1.0 / static_cast<double>(results_seen_) : 0.1;
    mean_unit_seconds_ += alpha * (eval_seconds - mean_unit_seconds_);
  }
  return Outcome::kAccepted;
}

void Scheduler::record_round_trip(double seconds) {
  if (!(seconds >= 0) || seconds > 1e6) return;
  if (round_trips_.size() < kRoundTrips) round_trips_.push_back(seconds);
  else round_trips_[next_round_trip_] = seconds;
  next_round_trip_ = (next_round_trip_ + 1) % kRoundTrips;
  std::vector<double> sorted = round_trips_;
  const size_t k = (sorted.size() * 9) / 10;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
  round_trip_p90_ = sorted[k];
}

namespace {

// Whether a copy is held by `worker_id`.
auto held_by(const std::string& worker_id) {
  return [&worker_id](const auto& copy) { return copy.worker_id == worker_id; };
}

}  // namespace

bool Scheduler::take_dropped_copy(int64_t unit_id, const std::string& worker_id) {
  if (const auto lost = presumed_lost_.find(unit_id); lost != presumed_lost_.end()) {
    const auto mine = std::find_if(lost->second.begin(), lost->second.end(), held_by(worker_id));
    if (mine != lost->second.end()) {
      lost->second.erase(mine);
      return true;
    }
  }
  if (const auto expired = expired_copies_.find(unit_id); expired != expired_copies_.end()) {
    const auto mine = std::find(expired->second.begin(), expired->second.end(), worker_id);
    if (mine != expired->second.end()) {
      expired->second.erase(mine);
      return true;
    }
  }
  return false;
}

void Scheduler::on_failure(int64_t unit_id, const std::string& worker_id) {
  const auto lease = leases_.find(unit_id);
  if (lease == leases_.end() || std::none_of(lease->second.begin(), lease->second.end(), held_by(worker_id))) {
    // The failure of a copy no longer out (its lease ran out, or a backup round presumed
    // it lost): a unit that hung its worker until the worker gave up on it still spends
    // its attempt. Once per copy: a duplicated report finds it taken.
    if (open_units_.count(unit_id) > 0 && take_dropped_copy(unit_id, worker_id)) spend_attempt(unit_id);
    return;
  }
  std::vector<Lease>& copies = lease->second;
  copies.erase(std::find_if(copies.begin(), copies.end(), held_by(worker_id)));
  if (copies.empty()) {
    leases_.erase(lease);
    requeue_front(unit_id, true);
  } else {
    spend_attempt(unit_id);  // the other copies may still answer
  }
}

bool Scheduler::spend_attempt(int64_t unit_id) {
  const auto open = open_units_.find(unit_id);
  if (open == open_units_.end()) return false;
  if (++open->second.attempts < options_.max_attempts) return true;
  quarantined_.push_back(open->second.span);
  ++quarantined_count_;
  open_units_.erase(open);
  leases_.erase(unit_id);
  presumed_lost_.erase(unit_id);
  expired_copies_.erase(unit_id);
  const auto q = std::find(queue_.begin(), queue_.end(), unit_id);
  if (q != queue_.end()) queue_.erase(q);
  return false;
}

bool Scheduler::requeue_front(int64_t unit_id, bool failed) {
  if (open_units_.count(unit_id) == 0) return false;
  if (failed && !spend_attempt(unit_id)) return false;
  if (std::find(queue_.begin(), queue_.end(), unit_id) == queue_.end()) queue_.push_front(unit_id);
  ++reissued_;
  return true;
}

void Scheduler::settle_transit(const Lease& lease) {
  const auto w = workers_.find(lease.worker_id);
  if (w != workers_.end())
    w->second.last_seq_received = std::max(w->second.last_seq_received, lease.worker_seq);
}

std::vector<UnitSpan> Scheduler::take_quarantined() {
  std::vector<UnitSpan> out;
  out.swap(quarantined_);
  return out;
}

void Scheduler::drop_worker(std::map<std::string, WorkerState>::iterator worker,
                            std::vector<std::pair<int64_t, bool>>& lost, std::vector<int64_t>& poisoned) {
  for (auto l = leases_.begin(); l != leases_.end();) {
    std::vector<Lease>& copies = l->second;
    bool acknowledged = false, held = false;
    for (auto c = copies.begin(); c != copies.end();) {
      if (c->worker_id == worker->first) {
        held = true;
        acknowledged = acknowledged || c->worker_seq <= worker->second.last_seq_received;
        c = copies.erase(c);
      } else {
        ++c;
      }
    }
    if (held && copies.empty()) {
      lost.emplace_back(l->first, acknowledged);
      l = leases_.erase(l);
      continue;
    }
    if (held && acknowledged) poisoned.push_back(l->first);
    ++l;
  }
  workers_.erase(worker);
  ++workers_lost_;
}

int Scheduler::requeue_lost(std::vector<std::pair<int64_t, bool>>& lost) {
  // Re-queue in descending id order at the front: the lowest id ends up first.
  std::sort(lost.rbegin(), lost.rend());
  int requeued = 0;
  for (const auto& [id, acknowledged] : lost) requeued += requeue_front(id, acknowledged);
  reissued_worker_lost_ += static_cast<uint64_t>(requeued);
  return requeued;
}

int Scheduler::on_restart(const std::string& worker_id) {
  const auto worker = workers_.find(worker_id);
  if (worker == workers_.end()) return 0;
  std::vector<std::pair<int64_t, bool>> lost;
  std::vector<int64_t> poisoned;
  drop_worker(worker, lost, poisoned);
  for (int64_t id : poisoned) spend_attempt(id);
  return requeue_lost(lost);
}

int Scheduler::expire(double now) {
  // Units whose last copy was held by a worker that went silent; `true` when the worker had
  // acknowledged the unit, so that its death counts against the unit (a poison unit), not
  // just against the network.
  std::vector<std::pair<int64_t, bool>> lost;
  std::vector<int64_t> poisoned;  // ... acknowledged by a dead worker, other copies still out
  for (auto it = workers_.begin(); it != workers_.end();) {
    const auto next = std::next(it);
    if (now - it->second.last_seen > options_.worker_timeout_s) drop_worker(it, lost, poisoned);
    it = next;
  }
  for (int64_t id : poisoned) spend_attempt(id);
  std::vector<int64_t> expired;  // units whose last copy's lease ran out
  for (auto l = leases_.begin(); l != leases_.end();) {
    std::vector<Lease>& copies = l->second;
    for (auto c = copies.begin(); c != copies.end();) {
      if (c->deadline < now) {
        settle_transit(*c);
        expired_copies_[l->first].push_back(c->worker_id);
        c = copies.erase(c);
      } else {
        ++c;
      }
    }
    if (copies.empty()) {
      expired.push_back(l->first);
      l = leases_.erase(l);
    } else {
      ++l;
    }
  }
  int requeued = requeue_lost(lost);
  std::sort(expired.rbegin(), expired.rend());
  for (int64_t id : expired) {
    reissued_lease_expired_ += requeue_front(id, false);
    ++requeued;
  }
  return requeued;
}

int Scheduler::total_threads() const {
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.serves_task ? w.threads : 0;
  return n;
}

std::vector<std::pair<std::string, int>> Scheduler::live_workers() const {
  std::vector<std::pair<std::string, int>> live;
  for (const auto& [id, w] : workers_)
    if (w.serves_task) live.emplace_back(id, std::max(1, w.threads));
  return live;
}

double Scheduler::lease_seconds() const {
  return std::max(options_.lease_floor_s, options_.lease_factor * mean_unit_seconds_);
}

double Scheduler::backup_delay() const {
  if (round_trip_p90_ < 0) return lease_seconds();
  return std::max(options_.backup_floor_s, options_.backup_factor * round_trip_p90_);
}

double Scheduler::backup_delay(const OpenUnit& unit) const {
  const double first = backup_delay();
  return std::min(first * std::ldexp(1.0, std::clamp(unit.backup_rounds + 1 - kBackupRoundsBeforeBackoff, 0, 30)), std::max(first, lease_seconds()));
}

double Scheduler::next_backup_due() const {
  if (!queue_.empty()) return HUGE_VAL;  // no backups while units wait for a first copy
  double due = HUGE_VAL;
  for (const auto& [id, copies] : leases_) due = std::min(due, newest_sent(copies) + backup_delay(open_units_.at(id)));
  return due;
}

void Scheduler::not_listening_for(double seconds) {
  if (!(seconds > 0)) return;
  for (auto& [id, w] : workers_) w.last_seen += seconds;
  for (auto& [id, copies] : leases_)
    for (Lease& c : copies) {
      c.deadline += seconds;
      c.sent += seconds;
    }
}

}  // namespace qdfleet
