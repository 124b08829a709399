// The units a worker's threads are evaluating and since when: a unit that outlives the unit
// timeout means a hung task (a plugin's endless loop), which the worker reports and ends
// (WorkerOptions::unit_timeout_s). Thread-safe.
#pragma once

#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "qdwire/eval_batch_t.hpp"

namespace qdfleet {

class UnitWatchdog {
 public:
  explicit UnitWatchdog(double timeout_s) : timeout_s_(timeout_s) {}

  // The calling thread starts evaluating `unit`, or has finished it.
  void started(const qdwire::eval_batch_t& unit);
  void finished();
  bool idle() const;  // no unit being evaluated

  struct Hung {
    qdwire::eval_batch_t unit;  // its header only: what a failure report needs
    double seconds = 0;
  };
  // The unit evaluating longest, when longer than the timeout (never with a timeout of 0).
  std::optional<Hung> hung() const;

 private:
  struct Running {
    std::chrono::steady_clock::time_point since;
    qdwire::eval_batch_t unit;
  };
  const double timeout_s_;
  mutable std::mutex mutex_;
  std::map<std::thread::id, Running> running_;
};

}  // namespace qdfleet
