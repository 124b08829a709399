// The fleet as the master hears it on its prefix: each worker id's process (from heartbeats:
// a duplicate id, or a restart), whether it serves the run's task, when a worker was last
// heard, and other masters publishing on the prefix; with the STATUS warnings of each
// (no worker, a duplicate id, a worker without the task, another master). io thread only.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/progress.h"
#include "proto/config.pb.h"
#include "qdwire/master_status_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {

class WorkerRoster {
 public:
  // warnings: the run's STATUS warnings; no_worker_warning_s: the silence warned of.
  WorkerRoster(const config::ExperimentConfig& config, ActiveWarnings& warnings, double no_worker_warning_s);

  struct Restart {
    bool restarted = false;  // a new process under the id of one heard a moment ago
    std::string previous, current;  // "host pid N" of each
  };
  // A heartbeat at time t: the worker's process, checked against the id's last one.
  Restart heard(const qdwire::worker_heartbeat_t& hb, double t);
  // Whether a worker whose heartbeat lists `tasks` serves the run's task; warns while it
  // does not, saying why it may not.
  bool serves_task(const std::string& worker_id, const std::vector<std::string>& tasks);
  // Whether a heartbeat of this worker has been heard.
  bool known(const std::string& worker_id) const { return identities_.count(worker_id) > 0; }
  // Another master's STATUS at time t.
  void heard_other_master(const qdwire::master_status_t& s, double t);
  // The master heard nothing for `seconds` (an emitter call on its thread): not the workers'
  // silence.
  void not_listening_for(double seconds) { last_worker_seen_ += seconds; }
  // The loop starts at t: the workers' silence counts from then.
  void start(double t) { last_worker_seen_ = t; }
  // Updates the conditions at time t, with `workers_alive` workers in the scheduler.
  void update_warnings(double t, int workers_alive);

 private:
  struct Identity {
    std::string identity;           // "host pid N" of its last heartbeat
    std::string previous_identity;  // of the process before, when the id changed hands
    double seen = 0;
    double conflict_until = 0;  // the duplicate-id warning holds until then
    bool lacks_task = false;    // its last heartbeat did not list the run's task
  };
  const config::ExperimentConfig& config_;
  const std::string task_key_;  // the run's task as workers announce theirs (task_key)
  ActiveWarnings& warnings_;
  const double no_worker_warning_s_;
  std::map<std::string, Identity> identities_;
  double last_worker_seen_ = 0;
  double other_master_until_ = 0;
};

}  // namespace qdfleet
