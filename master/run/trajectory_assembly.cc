#include "master/run/trajectory_assembly.h"

#include <cmath>

#include "common/wire/work_unit.h"

namespace qdfleet {

TrajectoryAssembly::TrajectoryAssembly(const TrajectoryShape& shape, int max_steps, int rows_per_chunk)
    : shape_(shape), max_steps_(max_steps), rows_per_chunk_(rows_per_chunk), width_(shape.row_width()) {}

std::string TrajectoryAssembly::add_chunk(const qdwire::trajectory_chunk_t& c, size_t bytes) {
  // What can be checked before the result says how long the stream is.
  if (chunk_shape(c) != shape_ || c.chunk < 0 || c.n_values <= 0 ||
      c.n_values % width_ != 0 || c.n_values / width_ > rows_per_chunk_ ||
      static_cast<int64_t>(c.values.size()) != c.n_values)
    return "trajectory chunk of the wrong shape";
  for (float v : c.values)
    if (!std::isfinite(v)) return "trajectory with non-finite values";
  Unit& u = units_[c.unit_id];
  if (u.has_result && !chunk_fits(c, shape_, u.rows, rows_per_chunk_))
    return "trajectory of the wrong length";
  if (u.chunks.count(c.chunk) > 0) return "";  // a copy from another attempt
  u.chunks.emplace(c.chunk, c.values);
  u.bytes += bytes;
  return "";
}

std::string TrajectoryAssembly::add_result(const qdwire::eval_result_t& r, size_t bytes) {
  if (!trajectories_fit(r, max_steps_, rows_per_chunk_)) return "trajectory of the wrong length";
  Unit& u = units_[r.unit_id];
  if (u.has_result) return "";
  u.has_result = true;
  u.result = r;
  u.rows = trajectory_rows(r);
  u.bytes += bytes;
  // Chunks that came first and do not belong to this stream.
  for (auto it = u.chunks.begin(); it != u.chunks.end();) {
    const int64_t first = static_cast<int64_t>(it->first) * rows_per_chunk_;
    const int64_t n = first < u.rows ? std::min<int64_t>(rows_per_chunk_, u.rows - first) : -1;
    if (n * width_ != static_cast<int64_t>(it->second.size())) {
      it = u.chunks.erase(it);
      ++dropped_chunks_;
    } else {
      ++it;
    }
  }
  return "";
}

bool TrajectoryAssembly::complete(int64_t unit_id) const {
  const auto it = units_.find(unit_id);
  return it != units_.end() && it->second.has_result &&
         static_cast<int32_t>(it->second.chunks.size()) == it->second.result.trajectory_chunks;
}

TrajectoryAssembly::Whole TrajectoryAssembly::take(int64_t unit_id) {
  Unit& u = units_.at(unit_id);
  // The stream, chunk by chunk (chunk indices 0..n-1 are all there and in order).
  std::vector<float> stream;
  stream.reserve(static_cast<size_t>(u.rows) * width_);
  for (const auto& [index, values] : u.chunks) stream.insert(stream.end(), values.begin(), values.end());
  Whole whole;
  whole.trajectories = split_trajectories(stream, shape_, u.result.steps,
                                          std::vector<uint8_t>(u.result.terminated.begin(), u.result.terminated.end()));
  whole.result = std::move(u.result);
  whole.encoded_bytes = u.bytes;
  units_.erase(unit_id);
  return whole;
}

void TrajectoryAssembly::forget(int64_t unit_id) { units_.erase(unit_id); }

}  // namespace qdfleet
