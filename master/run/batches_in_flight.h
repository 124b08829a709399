// The batches a run has out, one generation when synchronous and several in asynchronous
// mode: each batch's candidates and episode seeds, its results as units come back, the
// candidates still out, and the work units (numbered from 1 in each process) it was cut
// into. io thread only.
#pragma once

#include <cstdint>
#include <map>
#include <unordered_map>
#include <vector>

#include "master/archive/candidate_batch.h"
#include "master/emitters/emitter.h"
#include "master/run/scheduler.h"
#include "qdwire/eval_result_t.hpp"

namespace qdfleet {

class BatchesInFlight {
 public:
  struct Batch {
    CandidateBatch candidates;
    std::vector<int64_t> seeds;
    Evaluations results;
    int remaining = 0;  // candidates not yet back
  };
  struct UnitRef {
    uint64_t batch;
    UnitSpan span;
  };

  // A new batch, for its candidates to be written into.
  Batch& add(uint64_t index) { return batches_[index]; }
  // Readies batch `index` for evaluation: episode seeds from experiment_seed, every result
  // invalid until one comes, step counts when `steps`, trajectories when `trajectories`;
  // then cuts it into units (split_into_units) and returns them.
  std::vector<UnitSpan> issue(uint64_t index, uint64_t experiment_seed, int descriptor_dim, bool trajectories,
                              bool steps, int max_count, int max_bytes, const UnitCost& cost);
  Batch& at(uint64_t index) { return batches_.at(index); }
  const Batch& at(uint64_t index) const { return batches_.at(index); }
  size_t size() const { return batches_.size(); }
  bool empty() const { return batches_.empty(); }
  // The unit's place, while its batch is in flight (null otherwise).
  const UnitRef* unit(int64_t unit_id) const;
  // Whether this process ever issued the unit.
  bool issued(int64_t unit_id) const { return unit_id >= 1 && unit_id < next_unit_id_; }
  // Writes an OK result of a unit in flight into its batch's results.
  void store(const qdwire::eval_result_t& r, std::vector<Trajectory> trajectories);
  // `count` candidates of batch `index` are back (or given up on): true when none is left.
  bool candidates_back(uint64_t index, int count);
  // Removes batch `index` and its units, handing each unit id to `forget`.
  template <typename Forget>
  Batch take(uint64_t index, Forget forget) {
    auto node = batches_.extract(index);
    for (auto it = units_.begin(); it != units_.end();) {
      if (it->second.batch == index) {
        forget(it->first);
        it = units_.erase(it);
      } else {
        ++it;
      }
    }
    return std::move(node.mapped());
  }
  // Candidates asked for and not yet back.
  uint64_t outstanding() const { return outstanding_; }

 private:
  std::map<uint64_t, Batch> batches_;
  std::unordered_map<int64_t, UnitRef> units_;  // units of the batches in flight
  uint64_t outstanding_ = 0;
  int64_t next_unit_id_ = 1;
};

}  // namespace qdfleet
