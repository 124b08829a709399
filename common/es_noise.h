// ES perturbations as they travel on the wire: a sample is base + scale * eps(key), where
// eps is the project's standard normal stream (fill_normal) under `key`. The master and
// every worker rebuild the same sample from (base, key, scale) bit for bit, so an ES sample
// costs a key and a scale on the wire instead of a whole genotype.
#pragma once

#include <cstddef>
#include <cstdint>

namespace qdfleet {

// out[j] = base[j] + scale * eps_j(key) for j < dim; scale 0 copies base exactly. `out` may
// alias `base`.
void perturb(const float* base, size_t dim, uint64_t key, float scale, float* out);

}  // namespace qdfleet
