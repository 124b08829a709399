#include "common/es_noise.h"

#include <vector>

#include "common/rng.h"

namespace qdfleet {

void perturb(const float* base, size_t dim, uint64_t key, float scale, float* out) {
  if (scale == 0.0f) {
    if (out != base)
      for (size_t j = 0; j < dim; ++j) out[j] = base[j];
    return;
  }
  thread_local std::vector<float> eps;
  eps.resize(dim);
  fill_normal(key, 0, eps.data(), dim);
  // A plain loop built with -ffp-contract=off: one rounding per operation on every machine.
  for (size_t j = 0; j < dim; ++j) out[j] = base[j] + scale * eps[j];
}

}  // namespace qdfleet
