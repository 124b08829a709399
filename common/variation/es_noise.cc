#include "common/variation/es_noise.h"

#include <algorithm>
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

void normal_elements(uint64_t key, uint64_t first, float* out, size_t n) {
  if (n == 0) return;
  if (first % 2 == 0) return fill_normal(key, first / 2, out, n);
  // Starts on a sine half: draw its pair whole and drop the cosine.
  thread_local std::vector<float> pairs;
  pairs.resize(n + 1);
  fill_normal(key, first / 2, pairs.data(), n + 1);
  for (size_t j = 0; j < n; ++j) out[j] = pairs[j + 1];
}

void isoline_child(const float* x1, const float* x2, size_t dim, uint64_t key, uint64_t iso_element,
                   float iso_sigma, uint64_t line_element, float line_sigma, const float* lower,
                   const float* upper, float* out) {
  thread_local std::vector<float> eps;
  eps.resize(dim);
  normal_elements(key, iso_element, eps.data(), dim);
  float line = 0.0f;
  normal_elements(key, line_element, &line, 1);
  const float step = line_sigma * line;
  // A plain loop built with -ffp-contract=off: ((x1 + iso) + line term), then the clip.
  for (size_t j = 0; j < dim; ++j) {
    const float v = (x1[j] + iso_sigma * eps[j]) + step * (x2[j] - x1[j]);
    out[j] = std::min(std::max(v, lower[j]), upper[j]);
  }
}

}  // namespace qdfleet
