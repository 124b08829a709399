#include "master/run/worker_roster.h"

#include <algorithm>

#include "common/tasks/task_table.h"

namespace qdfleet {

WorkerRoster::WorkerRoster(const config::ExperimentConfig& config, ActiveWarnings& warnings,
                           double no_worker_warning_s)
    : config_(config), task_key_(task_key(config.task())), warnings_(warnings),
      no_worker_warning_s_(no_worker_warning_s) {}

WorkerRoster::Restart WorkerRoster::heard(const qdwire::worker_heartbeat_t& hb, double t) {
  last_worker_seen_ = t;
  Restart restart;
  // One id, two processes: each would get the other's units and evaluate them twice.
  const std::string identity = hb.host + " pid " + std::to_string(hb.pid);
  Identity& known = identities_[hb.worker_id];
  const double timeout_s = config_.scheduler().worker_timeout_s();
  if (!known.identity.empty() && known.identity != identity && t - known.seen < timeout_s) {
    if (identity == known.previous_identity || t < known.conflict_until) {
      warnings_.set("id:" + hb.worker_id, "worker id '" + hb.worker_id + "' is used by two processes (" +
                                              known.identity + ", " + identity + "): give each worker its own --id");
      known.conflict_until = t + 2 * timeout_s;
    } else {
      // A new process under the id of one heard a moment ago: a restart (a crash, a task
      // that hung).
      restart = {true, known.identity, identity};
    }
    known.previous_identity = known.identity;
  }
  known.identity = identity;
  known.seen = t;
  return restart;
}

bool WorkerRoster::serves_task(const std::string& worker_id, const std::vector<std::string>& tasks) {
  const bool serves = std::find(tasks.begin(), tasks.end(), task_key_) != tasks.end();
  identities_[worker_id].lacks_task = !serves;
  if (serves) {
    warnings_.clear("task:" + worker_id);
    return true;
  }
  // Another build of the same plugin, or no such task at all.
  const std::string name = config_.task().name();
  std::string other;
  for (const std::string& k : tasks)
    if (k.compare(0, name.size() + 1, name + "@") == 0) other = k;
  const bool external = config_.task().has_external();
  std::string hint;
  if (!other.empty())
    hint = "it has '" + other + "': give it the same build of the " + (external ? "function" : "plugin");
  else
    hint = external ? "an external task: serve it with qdfleet.serve" : "start it with the --plugin that provides it";
  warnings_.set("task:" + worker_id, "worker " + worker_id + " cannot evaluate this run's task '" + task_key_ +
                                         "' (" + hint + "): it gets no units");
  return false;
}

void WorkerRoster::heard_other_master(const qdwire::master_status_t& s, double t) {
  // Two runs on one prefix take each other's workers and results.
  other_master_until_ = t + 3 * config_.output().status_period_s() + 1;
  warnings_.set("other-master", "another master (run " + std::to_string(s.run_id) + ", experiment '" +
                                    s.experiment + "') publishes on prefix " + config_.channel_prefix() +
                                    ": give one of the runs its own channel_prefix");
}

void WorkerRoster::update_warnings(double t, int workers_alive) {
  if (workers_alive == 0 && t - last_worker_seen_ > no_worker_warning_s_)
    warnings_.set("no-worker", "no worker heard on prefix " + config_.channel_prefix() + " for " +
                                   std::to_string(static_cast<int>(t - last_worker_seen_)) +
                                   " s: are they started with this --lcm-url, --prefix and --key-file?");
  else
    warnings_.clear("no-worker");
  if (t > other_master_until_) warnings_.clear("other-master");
  for (auto& [id, known] : identities_) {
    if (t > known.conflict_until) warnings_.clear("id:" + id);
    if (known.lacks_task && t - known.seen > config_.scheduler().worker_timeout_s()) {
      known.lacks_task = false;  // gone
      warnings_.clear("task:" + id);
    }
  }
}

}  // namespace qdfleet
