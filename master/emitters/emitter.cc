#include "master/emitters/emitter.h"

#include "common/clock.h"

namespace qdfleet {

CandidateBatch Emitter::ask(uint64_t generation, const Archive& archive) {
  const auto t0 = std::chrono::steady_clock::now();
  phases_in_call_ = 0;
  CandidateBatch batch = do_ask(generation, archive);
  times_.ask_s += seconds_since(t0) - phases_in_call_;
  return batch;
}

InsertStats Emitter::tell(uint64_t generation, const CandidateBatch& candidates,
                          const Evaluations& evaluations, Archive& archive) {
  const auto t0 = std::chrono::steady_clock::now();
  phases_in_call_ = 0;
  const InsertStats stats = do_tell(generation, candidates, evaluations, archive);
  times_.tell_s += seconds_since(t0) - phases_in_call_;
  return stats;
}

void Emitter::keepalive() {
  if (!keepalive_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_keepalive_ < std::chrono::seconds(1)) return;
  last_keepalive_ = now;
  keepalive_();
}

Emitter::PhaseTimer::~PhaseTimer() {
  const double s = seconds_since(start_);
  emitter_.times_.*phase_ += s;
  emitter_.phases_in_call_ += s;
}

Evaluations Evaluations::slice(int first, int count) const {
  Evaluations e;
  e.fitness = fitness.segment(first, count);
  e.descriptors = descriptors.middleCols(first, count);
  e.valid.assign(valid.begin() + first, valid.begin() + first + count);
  if (!trajectories.empty())
    e.trajectories.assign(trajectories.begin() + first, trajectories.begin() + first + count);
  if (!steps.empty()) e.steps.assign(steps.begin() + first, steps.begin() + first + count);
  return e;
}

uint64_t Emitter::counted_environment_steps(const CandidateBatch& /*candidates*/, const Evaluations& evaluations) const {
  uint64_t total = 0;
  for (int32_t s : evaluations.steps) total += static_cast<uint64_t>(s);
  return total;
}

EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations,
                      const std::vector<int>& indices) {
  EvaluatedBatch b;
  const int n = static_cast<int>(indices.size());
  b.genotypes.resize(candidates.genotype_dim(), n);
  b.fitness.resize(n);
  b.descriptors.resize(evaluations.descriptors.rows(), n);
  b.valid.resize(n);
  for (int j = 0; j < n; ++j) {
    const int i = indices[j];
    b.genotypes.col(j) = candidates.genotype(i);
    b.fitness[j] = evaluations.fitness[i];
    b.descriptors.col(j) = evaluations.descriptors.col(i);
    b.valid[j] = evaluations.valid[i];
  }
  return b;
}

EvaluatedBatch lazy_offers(const CandidateBatch& candidates, const Evaluations& evaluations) {
  EvaluatedBatch b;
  b.genotype_of = [&candidates](int i, float* out) { candidates.write_genotype(i, out); };
  b.recipe_of = [&candidates](int i) { return candidates.recipe_of(i); };
  b.fitness = evaluations.fitness;
  b.descriptors = evaluations.descriptors;
  b.valid = evaluations.valid;
  return b;
}

EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations) {
  EvaluatedBatch b;
  b.genotypes = candidates.genotypes();
  b.fitness = evaluations.fitness;
  b.descriptors = evaluations.descriptors;
  b.valid = evaluations.valid;
  return b;
}

}  // namespace qdfleet
