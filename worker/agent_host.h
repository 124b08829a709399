// A worker's part in training PBT agents on the fleet (scheduler.agents_on_workers;
// proto/lcm/agent_blob_t.lcm, train_unit_t.lcm): the byte strings the master sent (learners,
// whole buffers, appended transitions), kept by their SHA-256 once whole and checked, and
// the buffers and learners it built itself, kept by name, so that an agent trained here
// last generation needs only its new transitions next time. A unit whose strings are not
// all here is answered with their names (the master sends them again or trains the agent
// itself). Every name is a digest of contents, so strings need no run of their own: a
// resumed or another run may use them too. Memory is bounded: the least recently used
// strings go first. Thread-safe: the io thread adds pieces, the pool's threads train.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "qdwire/agent_blob_t.hpp"
#include "qdwire/train_unit_t.hpp"

namespace qdfleet {

class AgentHost {
 public:
  explicit AgentHost(size_t max_bytes) : max_bytes_(max_bytes) {}

  // Takes a piece (well_formed). Returns why it refused one (empty when taken): a string whose bytes do not hash to its digest, or a
  // piece that contradicts the others of its string.
  std::string add(const qdwire::agent_blob_t& piece);

  struct Trained {
    std::vector<std::string> missing;  // what the unit names and is not here (then no learner)
    std::string learner;               // the trained learner's bytes
    std::string digest;                // ... and their digest
  };
  // Trains the unit's agent (well_formed) on the calling thread. Throws std::runtime_error
  // or std::invalid_argument on a unit it cannot train (a shape the strings do not fit, a
  // buffer that does not hash to its name).
  Trained train(const qdwire::train_unit_t& unit);

  size_t bytes() const;
  uint64_t evicted() const;

 private:
  using Bytes = std::shared_ptr<const std::string>;
  Bytes find(const std::string& name);
  void keep(const std::string& name, Bytes bytes);
  void evict_to(size_t max_bytes);  // under mutex_

  mutable std::mutex mutex_;
  size_t max_bytes_;
  struct Entry {
    Bytes bytes;
    uint64_t used = 0;
  };
  std::map<std::string, Entry> held_;
  struct Assembly {
    std::string bytes;
    std::set<int64_t> offsets;
    int64_t received = 0;
    uint64_t started = 0;
  };
  std::map<std::string, Assembly> assembling_;  // by digest
  size_t bytes_ = 0, assembling_bytes_ = 0;
  uint64_t clock_ = 0;
  uint64_t evicted_ = 0;
};

}  // namespace qdfleet
