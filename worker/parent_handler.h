// The worker's part in the parent protocol (scheduler.parent_references;
// proto/lcm/parent_genotypes_t.lcm): the elites the master announces, kept in a ParentCache,
// and the parents of the units that name them, asked for again when they do not come.
// Thread-safe: the io thread takes announcements, the pool's threads wait for parents.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "qdwire/eval_batch_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "worker/parent_cache.h"

namespace qdfleet {

// Thrown for a unit whose parents the master no longer has for anyone: its generation is
// complete, and the master would drop its answer.
struct LateUnit {};

class ParentHandler {
 public:
  struct Hooks {
    std::function<void(const std::string& key, const std::string& text)> warn;  // any thread
    // Asks the master for these elites (a work request naming them); from a pool thread.
    std::function<void(const std::vector<int64_t>& missing)> ask;
    std::function<bool()> stopping;  // the worker is stopping: waits end
  };
  ParentHandler(size_t max_bytes, double wait_s, Hooks hooks);

  // Whether an announcement's fields are consistent (counts, finite values, positive ids).
  static bool well_formed(const qdwire::parent_genotypes_t& m);
  // Takes a well-formed announcement of the run the worker serves (io thread).
  void add(const qdwire::parent_genotypes_t& m);
  // An undecodable or malformed announcement (counted, warned of).
  void reject();
  // An announcement's bytes on the wire, taken or not (io thread).
  void count_bytes(size_t size) { bytes_received_ += static_cast<int64_t>(size); }
  // The task's genotype bounds, for the parents rebuilt from recipes.
  void set_bounds(const std::vector<float>& lower, const std::vector<float>& upper) {
    cache_.set_bounds(lower, upper);
  }
  // The genotypes of the parents a unit names (rebuilding those held as recipes within
  // lower/upper), asking the master for those it lacks and waiting up to wait_s for them
  // (pool thread). Throws LateUnit when the master no longer has them, std::runtime_error
  // when they do not come or the worker stops.
  std::vector<ParentCache::Genotype> of_unit(const qdwire::eval_batch_t& unit, const float* lower,
                                             const float* upper);
  void stop() { cache_.stop(); }

  const ParentCache& cache() const { return cache_; }
  int64_t rejected() const { return rejected_; }
  int64_t missing_units() const { return missing_units_; }  // units given up on
  int64_t requests() const { return requests_; }            // requests sent
  int64_t asked() const { return asked_; }                  // elites they asked for
  int64_t bytes_received() const { return bytes_received_; }

 private:
  ParentCache cache_;
  const size_t max_bytes_;
  const double wait_s_;
  Hooks hooks_;
  uint64_t evicted_warned_ = 0;  // io thread: evictions warned of
  std::atomic<int64_t> rejected_{0}, missing_units_{0}, requests_{0}, asked_{0};
  int64_t bytes_received_ = 0;  // io thread
};

}  // namespace qdfleet
