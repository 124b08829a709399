#include "master/run/scheduler.h"

#include <algorithm>
#include <stdexcept>

namespace qdfleet {

Scheduler::Scheduler(SchedulerOptions options, int64_t run_id)
    : options_(options), run_id_(run_id) {}

int Scheduler::WorkerState::available() const {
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

void Scheduler::on_credit(const std::string& worker_id, int64_t run_id, int free_slots,
                          int64_t last_seq_received, int threads, double now) {
  WorkerState& w = workers_[worker_id];
  w.last_seen = now;
  w.free_slots = std::max(0, free_slots);
  // A worker that has not yet received a unit of this run reports another run's sequence.
  w.last_seq_received = run_id == run_id_ ? std::max(w.last_seq_received, last_seq_received)
                                          : w.last_seq_received;
  if (threads > 0) w.threads = threads;
}

std::vector<Assignment> Scheduler::assign(double now) {
  std::vector<Assignment> out;
  if (queue_.empty() || workers_.empty()) return out;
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
      ++w.last_seq_sent;
      leases_[unit_id] = Lease{id, now + lease_seconds(), w.last_seq_sent};
      out.push_back(Assignment{id, open_units_.at(unit_id).span, w.last_seq_sent});
      last_assigned_ = id;
      progress = true;
    }
  }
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
  if (const auto lease = leases_.find(unit_id); lease != leases_.end()) {
    if (lease->second.worker_id == worker_id) settle_transit(lease->second);
    leases_.erase(lease);
  }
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

void Scheduler::on_failure(int64_t unit_id, const std::string& worker_id) {
  const auto lease = leases_.find(unit_id);
  if (lease == leases_.end() || lease->second.worker_id != worker_id) return;
  leases_.erase(lease);
  requeue_front(unit_id, true);
}

bool Scheduler::requeue_front(int64_t unit_id, bool failed) {
  const auto open = open_units_.find(unit_id);
  if (open == open_units_.end()) return false;
  if (failed && ++open->second.attempts >= options_.max_attempts) {
    quarantined_.push_back(open->second.span);
    ++quarantined_count_;
    open_units_.erase(open);
    leases_.erase(unit_id);
    const auto q = std::find(queue_.begin(), queue_.end(), unit_id);
    if (q != queue_.end()) queue_.erase(q);
    return false;
  }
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

int Scheduler::expire(double now) {
  int requeued = 0;
  // Held by workers that went silent; `true` when the worker had acknowledged the unit, so
  // that its death counts against the unit (a poison unit), not just against the network.
  std::vector<std::pair<int64_t, bool>> lost;
  for (auto it = workers_.begin(); it != workers_.end();) {
    if (now - it->second.last_seen > options_.worker_timeout_s) {
      for (auto l = leases_.begin(); l != leases_.end();) {
        if (l->second.worker_id == it->first) {
          lost.emplace_back(l->first, l->second.worker_seq <= it->second.last_seq_received);
          l = leases_.erase(l);
        } else {
          ++l;
        }
      }
      it = workers_.erase(it);
      ++workers_lost_;
    } else {
      ++it;
    }
  }
  std::vector<int64_t> expired;
  for (const auto& [id, lease] : leases_)
    if (lease.deadline < now) expired.push_back(id);
  // Re-queue in descending id order at the front: the lowest id ends up first.
  std::sort(lost.rbegin(), lost.rend());
  std::sort(expired.rbegin(), expired.rend());
  for (const auto& [id, acknowledged] : lost) {
    reissued_worker_lost_ += requeue_front(id, acknowledged);
    ++requeued;
  }
  for (int64_t id : expired) {
    settle_transit(leases_.at(id));
    leases_.erase(id);
    reissued_lease_expired_ += requeue_front(id, false);
    ++requeued;
  }
  return requeued;
}

int Scheduler::total_threads() const {
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.threads;
  return n;
}

std::vector<std::pair<std::string, int>> Scheduler::live_workers() const {
  std::vector<std::pair<std::string, int>> live;
  for (const auto& [id, w] : workers_) live.emplace_back(id, std::max(1, w.threads));
  return live;
}

double Scheduler::lease_seconds() const {
  return std::max(options_.lease_floor_s, options_.lease_factor * mean_unit_seconds_);
}

void Scheduler::excuse(double seconds) {
  if (!(seconds > 0)) return;
  for (auto& [id, w] : workers_) w.last_seen += seconds;
  for (auto& [id, lease] : leases_) lease.deadline += seconds;
}

}  // namespace qdfleet
