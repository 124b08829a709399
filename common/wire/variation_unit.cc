#include "common/wire/variation_unit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "common/wire/own_address.h"
#include "common/wire/transport.h"

namespace qdfleet {

namespace {

bool finite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

// Floats of values that fit in a chunk of max_bytes (its header is under 128 bytes).
int64_t chunk_floats(int max_bytes) { return std::max<int64_t>(1, (max_bytes - 128) / 4); }

qdwire::learner_chunk_t chunk_header(int64_t run_id, int32_t epoch, int64_t generation) {
  qdwire::learner_chunk_t c{};
  c.utime = utime_now();
  c.run_id = run_id;
  c.epoch = epoch;
  c.generation = generation;
  return c;
}

}  // namespace

bool well_formed(const qdwire::variation_unit_t& u) {
  using namespace variation_unit;
  if (u.count < 1 || u.count > kMaxCount || u.genotype_dim < 1 || u.n_critic_hidden < 0 || u.n_critic_hidden > 16)
    return false;
  if (static_cast<size_t>(u.task_config_size) != u.task_config.size() ||
      static_cast<size_t>(u.n_critic_hidden) != u.critic_hidden.size() ||
      u.learner.size() != static_cast<size_t>(u.count) || u.key.size() != static_cast<size_t>(u.count) ||
      static_cast<int64_t>(u.n_parent_values) != static_cast<int64_t>(u.count) * u.genotype_dim ||
      u.parents.size() != static_cast<size_t>(u.n_parent_values))
    return false;
  for (int32_t h : u.critic_hidden)
    if (h < 1 || h > 4096) return false;
  for (int8_t l : u.learner)
    if (l < 0 || l >= kMaxLearners) return false;
  return u.steps >= 0 && u.steps <= 1000000 && std::isfinite(u.learning_rate) && u.learning_rate > 0 &&
         u.batch_size >= 1 && u.batch_size <= 65536 && u.buffer_added >= 1 && u.buffer_capacity >= 1 &&
         u.buffer_capacity <= 100000000 && finite(u.parents) &&
         (u.reply_address.empty() || valid_own_address(u.reply_address));
}

bool result_fits(const qdwire::variation_result_t& r, int count, int genotype_dim) {
  using Result = qdwire::variation_result_t;
  if (r.genotype_dim != genotype_dim) return false;
  if (r.status == Result::STATUS_OK)
    return r.count == count && static_cast<int64_t>(r.n_child_values) == static_cast<int64_t>(count) * genotype_dim &&
           r.children.size() == static_cast<size_t>(r.n_child_values) && finite(r.children);
  if (r.status != Result::STATUS_STALE || r.count != 0 || r.n_child_values != 0) return false;
  if (r.n_missing < 0 || r.n_missing > variation_unit::kMaxMissingRanges ||
      r.missing_first.size() != static_cast<size_t>(r.n_missing) || r.missing_count.size() != r.missing_first.size())
    return false;
  for (int i = 0; i < r.n_missing; ++i)
    if (r.missing_first[i] < 0 || r.missing_count[i] < 1 || r.missing_count[i] > INT64_MAX - r.missing_first[i])
      return false;
  for (int8_t l : r.missing_critics)
    if (l < 0 || l >= variation_unit::kMaxLearners) return false;
  return r.n_missing_critics >= 0 && r.missing_critics.size() == static_cast<size_t>(r.n_missing_critics);
}

std::vector<qdwire::learner_chunk_t> critic_chunks(int64_t run_id, int32_t epoch, int64_t generation, int learner,
                                                   const float* values, int64_t count, int max_bytes) {
  std::vector<qdwire::learner_chunk_t> chunks;
  const int64_t per = chunk_floats(max_bytes);
  for (int64_t first = 0; first < count; first += per) {
    qdwire::learner_chunk_t c = chunk_header(run_id, epoch, generation);
    c.kind = qdwire::learner_chunk_t::KIND_CRITIC;
    c.learner = static_cast<int8_t>(learner);
    c.total = count;
    c.first = first;
    c.width = 1;
    c.values.assign(values + first, values + std::min(count, first + per));
    c.n_values = static_cast<int32_t>(c.values.size());
    chunks.push_back(std::move(c));
  }
  return chunks;
}

int64_t observation_chunk_rows(int width, int max_bytes) {
  return std::max<int64_t>(1, chunk_floats(max_bytes) / width);
}

std::vector<qdwire::learner_chunk_t> observation_chunks(
    int64_t run_id, int32_t epoch, int64_t generation, int64_t capacity, int width, int64_t first, int64_t count,
    const std::function<const float*(int64_t index)>& observation, int max_bytes) {
  std::vector<qdwire::learner_chunk_t> chunks;
  const int64_t rows = observation_chunk_rows(width, max_bytes);
  for (int64_t at = first; at < first + count; at += rows) {
    qdwire::learner_chunk_t c = chunk_header(run_id, epoch, generation);
    c.kind = qdwire::learner_chunk_t::KIND_OBSERVATIONS;
    c.total = capacity;
    c.first = at;
    c.width = width;
    const int64_t n = std::min(rows, first + count - at);
    c.values.resize(static_cast<size_t>(n * width));
    for (int64_t r = 0; r < n; ++r) std::copy_n(observation(at + r), width, c.values.begin() + r * width);
    c.n_values = static_cast<int32_t>(c.values.size());
    chunks.push_back(std::move(c));
  }
  return chunks;
}

}  // namespace qdfleet
