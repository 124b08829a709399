// The format of policy-gradient variation on the workers (proto/lcm/variation_unit_t.lcm,
// variation_result_t.lcm, learner_chunk_t.lcm): the checks each side makes of what the other
// sent, and the cutting of the learners' critics and observations into chunks.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/variation_unit_t.hpp"

namespace qdfleet {
namespace variation_unit {

// Most children in a unit and most learners a run may have.
constexpr int kMaxCount = 1024;
constexpr int kMaxLearners = 8;
// Most missing ranges a stale result lists.
constexpr int kMaxMissingRanges = 16;
// Encoded bytes a child adds to a unit besides its parent (learner, key).
constexpr int kBytesPerChild = 1 + 8;
inline int overhead_bytes(size_t task_config_bytes) { return 256 + static_cast<int>(task_config_bytes); }

}  // namespace variation_unit

// Whether a decoded unit is consistent: array sizes, counts and settings in range, and a
// reply address that is empty or valid (valid_own_address).
bool well_formed(const qdwire::variation_unit_t& unit);
// Whether an OK result holds exactly `count` children of `genotype_dim` finite values, or a
// stale one consistent ranges and learners.
bool result_fits(const qdwire::variation_result_t& result, int count, int genotype_dim);

// The chunks of `values` (a critic's parameters) of at most max_bytes each on the wire.
std::vector<qdwire::learner_chunk_t> critic_chunks(int64_t run_id, int32_t epoch, int64_t generation, int learner,
                                                   const float* values, int64_t count, int max_bytes);
// Rows of `width` floats in an observation chunk of at most max_bytes.
int64_t observation_chunk_rows(int width, int max_bytes);
// The chunks of the observations of transitions [first, first + count) of a buffer of
// `capacity`, `observation(index)` giving each one's `width` floats, at most max_bytes each.
std::vector<qdwire::learner_chunk_t> observation_chunks(
    int64_t run_id, int32_t epoch, int64_t generation, int64_t capacity, int width, int64_t first, int64_t count,
    const std::function<const float*(int64_t index)>& observation, int max_bytes);

}  // namespace qdfleet
