// What a worker knows of the masters on its bus, from their STATUS messages: the run the
// master of its prefix names, and the conditions its heartbeats warn of (no master heard,
// two masters on one prefix, messages without a valid HMAC tag, a master that signs when
// the worker has no key). io thread only.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/progress.h"
#include "qdwire/master_status_t.hpp"

namespace qdfleet {

class MasterWatch {
 public:
  using Clock = std::chrono::steady_clock;
  // prefix: the worker's channel prefix; no_master_warning_s: the silence that is warned of.
  MasterWatch(std::string prefix, double no_master_warning_s, bool quiet);

  // The worker starts listening: a master's silence counts from now.
  void start() { last_status_ = Clock::now(); }

  struct Heard {
    bool new_run = false;    // a running master not announced to yet: announce at once
    bool completed = false;  // a run that completed, for the first time
  };
  Heard on_status(const qdwire::master_status_t& status);
  // A STATUS this worker could not decode that is signed: it has no key.
  void heard_signed_status() {
    warnings_.set("signed", "the master signs its messages (--key-file) but this worker has no "
                            "key: give it the master's --key-file");
  }
  // A STATUS on another prefix (never read): named when none is heard on the worker's own.
  void heard_other_prefix(const std::string& prefix) { other_prefixes_[prefix] = Clock::now(); }
  // The io thread was busy for `late` (a late timer): messages waited unread, so that time
  // is not the master's silence.
  void not_listening_for(Clock::duration late) { last_status_ += late; }
  // Updates the conditions before a heartbeat: `auth_rejected` messages dropped so far for
  // want of a valid tag, the last on `last_rejected_channel`.
  void update(uint64_t auth_rejected, const std::string& last_rejected_channel);
  std::vector<std::string> warnings() const { return warnings_.texts(); }

  // The run and epoch of the last STATUS of a running master (0: none yet).
  int64_t status_run_id() const { return status_run_id_; }
  int32_t status_epoch() const { return status_epoch_; }

 private:
  const std::string prefix_;
  const double no_master_warning_s_;
  ActiveWarnings warnings_;
  Clock::time_point last_status_, last_run_seen_;
  int64_t last_run_id_ = 0;
  std::map<std::string, Clock::time_point> other_prefixes_;
  uint64_t auth_rejected_ = 0;
  int64_t announced_run_id_ = 0;
  int64_t done_run_id_ = 0;
  int64_t status_run_id_ = 0;
  int32_t status_epoch_ = 0;
};

}  // namespace qdfleet
