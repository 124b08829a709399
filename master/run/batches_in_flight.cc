#include "master/run/batches_in_flight.h"

#include <limits>
#include <utility>

#include "master/run/generation.h"

namespace qdfleet {

std::vector<UnitSpan> BatchesInFlight::issue(uint64_t index, uint64_t experiment_seed, int descriptor_dim,
                                             bool trajectories, bool steps, int max_count, int max_bytes,
                                             const UnitCost& cost) {
  Batch& batch = batches_.at(index);
  const int n = batch.candidates.size();
  batch.seeds.resize(n);
  for (int i = 0; i < n; ++i) batch.seeds[i] = episode_seed(experiment_seed, index, i);
  batch.results.fitness.setConstant(n, -std::numeric_limits<double>::infinity());
  batch.results.descriptors.setZero(descriptor_dim, n);
  batch.results.valid.assign(n, 0);
  if (trajectories) batch.results.trajectories.assign(n, Trajectory());
  if (steps) batch.results.steps.assign(n, 0);
  batch.remaining = n;
  outstanding_ += static_cast<uint64_t>(n);
  std::vector<UnitSpan> spans;
  for (const CandidateSpan& c : split_into_units(batch.candidates, max_count, max_bytes, cost)) {
    UnitSpan u{next_unit_id_++, c.first, c.count};
    units_[u.unit_id] = UnitRef{index, u};
    spans.push_back(u);
  }
  return spans;
}

const BatchesInFlight::UnitRef* BatchesInFlight::unit(int64_t unit_id) const {
  const auto it = units_.find(unit_id);
  return it == units_.end() ? nullptr : &it->second;
}

void BatchesInFlight::store(const qdwire::eval_result_t& r, std::vector<Trajectory> trajectories) {
  const UnitRef& ref = units_.at(r.unit_id);
  Batch& batch = batches_.at(ref.batch);
  const int d = static_cast<int>(batch.results.descriptors.rows());
  for (int i = 0; i < r.count; ++i) {
    const int j = ref.span.first + i;
    batch.results.fitness[j] = r.fitness[i];
    for (int k = 0; k < d; ++k) batch.results.descriptors(k, j) = r.descriptors[i * d + k];
    batch.results.valid[j] = r.valid[i] ? 1 : 0;
    if (!trajectories.empty()) batch.results.trajectories[j] = std::move(trajectories[i]);
    if (!batch.results.steps.empty()) batch.results.steps[j] = r.steps[i];
  }
}

bool BatchesInFlight::candidates_back(uint64_t index, int count) {
  Batch& batch = batches_.at(index);
  batch.remaining -= count;
  outstanding_ -= static_cast<uint64_t>(count);
  return batch.remaining == 0;
}

}  // namespace qdfleet
