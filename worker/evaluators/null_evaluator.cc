#include "worker/evaluators/null_evaluator.h"

#include <cmath>
#include <cstring>
#include <utility>

#include "common/rng.h"

namespace qdfleet {

namespace {

// A hash of the genotype's bits and the seed: equal genotypes (bit for bit) and seeds give
// equal results on every machine.
uint64_t hash_of(const float* x, int n, int64_t seed) {
  uint64_t h = mix64(static_cast<uint64_t>(seed) ^ kGoldenGamma);
  int i = 0;
  for (; i + 1 < n; i += 2) {
    uint64_t word;
    std::memcpy(&word, x + i, sizeof word);
    h = mix64(h ^ word);
  }
  if (i < n) {
    uint32_t last;
    std::memcpy(&last, x + i, sizeof last);
    h = mix64(h ^ last);
  }
  return h;
}

double unit_interval(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

}  // namespace

NullEvaluator::NullEvaluator(TaskSpec spec) : spec_(std::move(spec)) {}

void NullEvaluator::evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                             double* descriptors, uint8_t* valid, int32_t* steps) {
  const int g = spec_.genotype_dim;
  std::vector<uint64_t> identities(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) identities[i] = hash_of(genotypes + static_cast<size_t>(i) * g, g, seeds[i]);
  evaluate_identities(identities.data(), count, fitness, descriptors, valid, steps);
}

void NullEvaluator::evaluate_identities(const uint64_t* identities, int count, double* fitness,
                                        double* descriptors, uint8_t* valid, int32_t* steps) const {
  const int d = spec_.descriptor_dim;
  for (int i = 0; i < count; ++i) {
    uint64_t h = identities[i];
    fitness[i] = unit_interval(h) - spec_.qd_offset;
    for (int k = 0; k < d; ++k) {
      h = mix64(h + kGoldenGamma);
      const double lo = spec_.descriptor_lower[k], hi = spec_.descriptor_upper[k];
      const double u = unit_interval(h);
      descriptors[static_cast<size_t>(i) * d + k] = std::isfinite(lo) && std::isfinite(hi) ? lo + u * (hi - lo) : u;
    }
    valid[i] = 1;
    if (steps != nullptr) steps[i] = spec_.episode_length;
  }
}

}  // namespace qdfleet
