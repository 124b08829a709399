// Variation as it travels on the wire. An ES sample is base + scale * eps(key), where eps
// is the project's standard normal stream (fill_normal) under `key`; an Iso+LineDD child is
// rebuilt from its two parents and the positions of its noise in its generation's stream.
// The master and every worker rebuild the same genotype from these few numbers bit for bit,
// so a sample or a child costs a few bytes on the wire instead of a whole genotype.
#pragma once

#include <cstddef>
#include <cstdint>

namespace qdfleet {

// out[j] = base[j] + scale * eps_j(key) for j < dim; scale 0 copies base exactly. `out` may
// alias `base`.
void perturb(const float* base, size_t dim, uint64_t key, float scale, float* out);

// n standard normals from element `first` of stream `key` on: element e is the cosine
// (e even) or sine (e odd) half of fill_normal's pair e / 2, so Rng(key, c).normals(out, n)
// writes elements 2c .. 2c + n - 1.
void normal_elements(uint64_t key, uint64_t first, float* out, size_t n);

// The Iso+LineDD child of x1 and x2 (master/emitters/isoline.h):
//   out = clip(x1 + iso_sigma * eps + (line_sigma * l) * (x2 - x1), lower, upper)
// with eps = normal_elements(key, iso_element, dim) and l = element line_element of the
// same stream. `out` must not alias x1 or x2.
void isoline_child(const float* x1, const float* x2, size_t dim, uint64_t key, uint64_t iso_element,
                   float iso_sigma, uint64_t line_element, float line_sigma, const float* lower,
                   const float* upper, float* out);

}  // namespace qdfleet
