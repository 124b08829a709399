// Puts together the trajectories of the work units that asked for them: a unit's result
// (its step counts) and its trajectory chunks arrive as separate messages, in any order, and
// a re-issued unit's copies are the same bytes (common/wire/work_unit.h), so chunks from
// several attempts complete one unit. A unit is whole when its result and every chunk its
// stream needs are in; nothing of it enters an emitter before that.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/learning/trajectory.h"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"

namespace qdfleet {

class TrajectoryAssembly {
 public:
  TrajectoryAssembly(const TrajectoryShape& shape, int max_steps, int rows_per_chunk);

  int rows_per_chunk() const { return rows_per_chunk_; }

  // A chunk of a unit in flight. Returns the reason it is refused ("" when kept or already
  // held): a chunk whose shape, length or values cannot be the unit's.
  std::string add_chunk(const qdwire::trajectory_chunk_t& chunk, size_t encoded_bytes);
  // The OK result of a unit in flight, already checked by result_fits(). Returns the reason
  // it is refused ("" when kept, or when the unit already holds one). Chunks held before it
  // that do not fit its stream are dropped and counted in dropped_chunks().
  std::string add_result(const qdwire::eval_result_t& result, size_t encoded_bytes);

  // Whether the unit holds its result and all its chunks.
  bool complete(int64_t unit_id) const;
  // A complete unit: its result, its candidates' trajectories in unit order (invalid ones
  // empty) and the encoded bytes of its result and chunks.
  struct Whole {
    qdwire::eval_result_t result;
    std::vector<Trajectory> trajectories;
    size_t encoded_bytes = 0;
  };
  // Takes a complete unit out (and forgets it).
  Whole take(int64_t unit_id);
  // Forgets a unit (answered, given up on, or its batch is done).
  void forget(int64_t unit_id);

  size_t units_held() const { return units_.size(); }
  uint64_t dropped_chunks() const { return dropped_chunks_; }

 private:
  struct Unit {
    bool has_result = false;
    qdwire::eval_result_t result;
    int64_t rows = 0;                           // of the stream, known with the result
    std::map<int32_t, std::vector<float>> chunks;  // chunk index -> values
    size_t bytes = 0;                           // encoded bytes of what is held
  };
  TrajectoryShape shape_;
  int max_steps_, rows_per_chunk_, width_;
  std::unordered_map<int64_t, Unit> units_;
  uint64_t dropped_chunks_ = 0;
};

}  // namespace qdfleet
