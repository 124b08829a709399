// The worker's part in training PBT agents on the fleet (scheduler.agents_on_workers;
// proto/lcm/train_unit_t.lcm): the agents it hosts (AgentHost), fed by agent pieces, and the
// answers to the train units it is sent. Thread-safe: the io thread adds pieces, the pool's
// threads train.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "qdwire/agent_blob_t.hpp"
#include "qdwire/train_result_t.hpp"
#include "qdwire/train_unit_t.hpp"
#include "worker/agent_host.h"

namespace qdfleet {

class TrainingHandler {
 public:
  explicit TrainingHandler(size_t max_bytes) : agents_(max_bytes) {}

  // Takes a well-formed agent piece (io thread). Returns why it refused it (empty when taken).
  std::string add_piece(const qdwire::agent_blob_t& piece) { return agents_.add(piece); }
  // The answers of `worker_id` to a well-formed unit: the trained learner in pieces of at
  // most unit.piece_bytes (STATUS_OK), the strings it lacks (STATUS_STALE), or why it cannot
  // train the agent (STATUS_BAD_UNIT, with `error`). Their time and utime are the caller's
  // to set.
  std::vector<qdwire::train_result_t> train(const qdwire::train_unit_t& unit, const std::string& worker_id);

  int64_t agents_trained() const { return agents_trained_; }
  int64_t stale() const { return stale_; }

 private:
  AgentHost agents_;
  std::atomic<int64_t> agents_trained_{0}, stale_{0};
};

}  // namespace qdfleet
