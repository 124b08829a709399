// The worker's part in policy-gradient variation (scheduler.policy_gradients_on_workers;
// proto/lcm/variation_unit_t.lcm): a replica of the master's learners, fed by learner
// chunks, and the children of the variation units it is sent, computed against it.
// Thread-safe: the io thread adds chunks, the pool's threads compute children.
#pragma once

#include <atomic>
#include <cstdint>
#include <shared_mutex>
#include <string>

#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/variation_unit_t.hpp"
#include "worker/learner_replica.h"

namespace qdfleet {

class VariationHandler {
 public:
  // Takes a learner chunk (io thread). Returns why it refused it (empty when taken).
  std::string add_learner(const qdwire::learner_chunk_t& chunk);
  // The answer of `worker_id` to a well-formed unit: its children (STATUS_OK), what the
  // replica lacks for it (STATUS_STALE), or why it cannot be varied (STATUS_BAD_UNIT, with
  // `error`). Its time and utime are the caller's to set.
  qdwire::variation_result_t vary(const qdwire::variation_unit_t& unit, const std::string& worker_id);

  int64_t children_computed() const { return children_computed_; }
  int64_t stale() const { return stale_; }

 private:
  std::shared_mutex mutex_;  // written by the io thread (chunks), read by the pool (units)
  LearnerReplica replica_;
  std::atomic<int64_t> children_computed_{0};
  std::atomic<int64_t> stale_{0};
};

}  // namespace qdfleet
