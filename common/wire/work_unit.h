// The work-unit format, both ways: a unit of candidates from the master to one worker
// (qdwire::eval_batch_t, proto/lcm/eval_batch_t.lcm) and its evaluations back
// (qdwire::eval_result_t). The master writes units with WorkUnitWriter and checks results
// with result_fits(); a worker checks units with well_formed(), rebuilds the genotypes with
// rebuild_genotypes() and answers with a WorkResult.
//
// A unit carries each distinct base genotype once, or only its elite id when the worker holds
// it (parent_genotypes_t), and every candidate as (base index, noise scale, noise key,
// episode seed): genotype = base + scale * eps(key), eps being the project's normal stream
// (common/variation/es_noise.h), scale 0 the base itself; an Iso+LineDD child adds its partner and its
// noise's positions. So an ES sample costs kBytesPerCandidate bytes and a MAP-Elites child
// kBytesPerCandidate + kBytesPerIsoline plus its parents' references instead of a whole
// genotype.
#pragma once

#include <climits>
#include <cstdint>
#include <string>
#include <vector>

#include "common/exploration.h"
#include "common/tasks/trajectory_shape.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"

#include <vector>

namespace qdfleet {
namespace work_unit {

// Encoded bytes a candidate adds: base index (int16), scale (float), key and seed (int64),
// and its exploration scale (float) in a unit of exploring episodes.
constexpr int kBytesPerCandidate = 2 + 4 + 8 + 8 + 4;
// What an isoline child adds: partner index (int16), line scale (float), two elements (int64).
constexpr int kBytesPerIsoline = 2 + 4 + 8 + 8;
// Encoded bytes of a parent reference: elite id and digest.
constexpr int kBytesPerParentRef = 8 + 8;
// Base indices are int16 on the wire.
constexpr int kMaxBases = 32767;
// The largest exploration noise scale a unit may carry.
constexpr float kMaxExploration = kMaxExplorationScale;
// Encoded bytes of a base genotype.
inline int64_t base_bytes(int genotype_dim) { return 4LL * genotype_dim; }
// A bound on the encoded bytes of everything else: the header fields, the array lengths
// and the task config.
inline int overhead_bytes(size_t task_config_bytes) { return 256 + static_cast<int>(task_config_bytes); }

}  // namespace work_unit

// Builds the units of one run; the master's only way to write one.
class WorkUnitWriter {
 public:
  // task_config: the serialized config::TaskConfig every unit carries.
  WorkUnitWriter(int64_t run_id, int32_t epoch, const std::string& task_config, int genotype_dim);

  // Starts unit `unit_id`: its first candidate is candidate `first_index` of batch
  // `generation`, and it is the worker's `worker_seq`-th unit.
  void begin(int64_t unit_id, int64_t generation, int64_t first_index, int64_t worker_seq);
  // Appends a candidate: base + scale * eps(noise_key). `base_id` (>= 0, its index in the
  // batch) identifies the base within its batch, so each distinct base goes into a unit
  // once; `base` points to genotype_dim floats; `exploration` > 0 makes it an exploring
  // episode (eval_batch_t.lcm). Throws std::length_error past work_unit::kMaxBases bases,
  // std::invalid_argument on a negative id.
  void add(int base_id, const float* base, float scale, uint64_t noise_key, int64_t episode_seed,
           float exploration = 0.0f);
  // A base as add_isoline takes it: `id` identifies it within its batch; an elite (elite
  // id > 0) goes as a reference (elite, digest) while parent references are on, else whole.
  struct Base {
    int id;
    const float* values;
    int64_t elite = 0;
    uint64_t digest = 0;
  };
  // Appends the Iso+LineDD child of `base` and `partner` (common/variation/es_noise.h isoline_child).
  void add_isoline(const Base& base, const Base& partner, float iso_sigma, float line_sigma, uint64_t noise_key,
                   uint64_t iso_element, uint64_t line_element, int64_t episode_seed);
  // Whether the units begun from now on name elite bases by reference (default on).
  void set_parent_refs(bool on) { parent_refs_ = on; }
  // Asks the units begun from now on for trajectories in chunks of `rows` rows (0: none).
  void set_trajectory_chunk_rows(int rows) { trajectory_chunk_rows_ = rows; }
  // The units begun from now on ask for their answers at `address` ("": the shared group).
  void set_reply_address(const std::string& address) { reply_address_ = address; }
  // The unit so far, time-stamped now.
  const qdwire::eval_batch_t& unit();

 private:
  qdwire::eval_batch_t unit_;
  // The slot of a base, added inline or by reference if it is new: k >= 0 is inline base k,
  // -1 - r reference r. Units index the inline bases first, so the indices are only known
  // once the unit is complete (unit()).
  int slot(const Base& base);
  int16_t unit_index(int slot) const;
  void append(int base_slot, float scale, uint64_t noise_key, int64_t episode_seed, float exploration);
  static constexpr int kNoSlot = INT32_MIN;
  std::vector<int> slot_;              // base_id -> slot, kNoSlot: not in this unit
  std::vector<int> base_ids_;          // the ids with a slot in this unit
  std::vector<int> base_slot_;         // per candidate
  std::vector<int> partner_slot_;      // per candidate while the unit has isoline children
  static constexpr int kNoPartner = INT32_MIN;
  bool parent_refs_ = true;
  int trajectory_chunk_rows_ = 0;
  std::string reply_address_;
  bool exploring_ = false;  // a candidate of the unit begun last explores
};

// Whether a decoded unit is consistent: array sizes, base indices in range, finite scales,
// exploration scales finite, in [0, kMaxExploration], and only with trajectories, and a
// reply address that is empty or valid (valid_own_address).
bool well_formed(const qdwire::eval_batch_t& unit);

// Candidate i's identity in `unit`, a hash of its recipe: its bases' genotype digests (a base
// travelling whole is hashed, one named by reference has its digest in the unit), noise key,
// scales, isoline positions and episode seed: the same whether its parents travel whole or by
// reference, and different for different candidates but for hash collisions.
uint64_t recipe_identity(const qdwire::eval_batch_t& unit, const std::vector<uint64_t>& base_digests, int i);
// The digests of the unit's bases, in base-index order (whole ones first, then references).
std::vector<uint64_t> base_digests(const qdwire::eval_batch_t& unit);

// Writes the genotypes of candidates [first, first + count) of a well-formed unit to `out`
// (genotype_dim floats each), bit for bit the master's. `parents[r]` is the genotype of
// parent reference r (unit.n_parent_refs of them, checked by the caller); `lower` and
// `upper` the task's genotype bounds (for isoline children; null when the unit has none).
void rebuild_genotypes(const qdwire::eval_batch_t& unit, int first, int count, float* out,
                       const std::vector<const float*>& parents = {}, const float* lower = nullptr,
                       const float* upper = nullptr);
// Whether the unit has isoline children (it then needs the task's bounds).
bool has_isoline_children(const qdwire::eval_batch_t& unit);

// A worker's answer to one unit.
class WorkResult {
 public:
  // An OK answer to `unit` from `worker_id`, with no evaluations yet.
  WorkResult(const qdwire::eval_batch_t& unit, const std::string& worker_id);
  // Room for `count` evaluations of `descriptor_dim` values, all invalid until written.
  void resize(int count, int descriptor_dim);
  // The unit could not be evaluated: STATUS_BAD_UNIT (bad_unit) or STATUS_TASK_ERROR, no
  // evaluations.
  void fail(bool bad_unit, const std::string& error);
  qdwire::eval_result_t& message() { return result_; }

 private:
  qdwire::eval_result_t result_;
};

// Trajectories (proto/lcm/trajectory_chunk_t.lcm), rows of shape.row_width() floats.
// Rows in the largest chunk that fits `max_bytes` on the wire (at least 1).
int trajectory_chunk_rows(const TrajectoryShape& shape, int max_bytes);
// Rows of a result's trajectory stream: steps + 1 for each candidate that ran.
int64_t trajectory_rows(const qdwire::eval_result_t& result);
// Sets a result's step counts (steps, terminated) for a unit that asked for no trajectories.
void set_steps(qdwire::eval_result_t& result, const std::vector<int32_t>& steps);
// Sets a result's trajectory fields (steps, terminated, trajectory_chunks) and returns its
// chunks, cut from `rows` (the stream) every `rows_per_chunk` rows.
std::vector<qdwire::trajectory_chunk_t> make_trajectory_chunks(
    qdwire::eval_result_t& result, const std::vector<int32_t>& steps,
    const std::vector<uint8_t>& terminated, const TrajectoryShape& shape,
    const std::vector<float>& rows, int rows_per_chunk);
// Whether a fitting OK result (result_fits) of a task whose episodes run at most max_steps
// steps has a step count per candidate, in [1, max_steps] for a valid one and 0 for an
// invalid one (never terminated).
bool steps_fit(const qdwire::eval_result_t& result, int max_steps);
// Whether the trajectory fields of a fitting OK result are consistent with a unit that asked
// for chunks of rows_per_chunk rows of episodes of at most max_steps steps: steps_fit, and as
// many chunks as the stream needs.
bool trajectories_fit(const qdwire::eval_result_t& result, int max_steps, int rows_per_chunk);
// Whether `chunk` can be chunk chunk.chunk of such a result's stream of `rows` rows: the
// shape, its number of values and finite values.
bool chunk_fits(const qdwire::trajectory_chunk_t& chunk, const TrajectoryShape& shape, int64_t rows,
                int rows_per_chunk);
// The shape a chunk says it has.
inline TrajectoryShape chunk_shape(const qdwire::trajectory_chunk_t& c) {
  return {c.obs_dim, c.action_dim, c.state_dim};
}

// Whether an OK result holds exactly `count` evaluations of `descriptor_dim` values.
bool result_fits(const qdwire::eval_result_t& result, int count, int descriptor_dim);
// Whether evaluation i of a fitting result (see result_fits) has a finite fitness and
// descriptor; workers mark one that has not invalid before sending it.
bool evaluation_finite(const qdwire::eval_result_t& result, int i);
// Whether every evaluation marked valid is finite (a valid NaN is a forgery).
bool valid_values_finite(const qdwire::eval_result_t& result);

}  // namespace qdfleet
