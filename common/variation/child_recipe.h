// A candidate as its recipe rather than its genes, as the master describes it to the workers:
// base + scale * eps(noise_key) (an ES sample, a Gaussian child, the base itself for scale
// 0), or with a partner the Iso+LineDD child of base and partner (es_noise.h). The master's
// batches (master/archive/candidate_batch.h) and the workers' units (common/wire/work_unit.h)
// keep recipes in their own layouts; both build genes with rebuild_child, so they agree bit
// for bit.
#pragma once

#include <cstddef>
#include <cstdint>

namespace qdfleet {

struct ChildRecipe {
  float scale = 0;  // the noise's scale; an isoline child's iso_sigma
  uint64_t noise_key = 0;
  bool isoline = false;  // an Iso+LineDD child: a partner, and the fields below
  float line_scale = 0;  // line_sigma
  uint64_t iso_element = 0, line_element = 0;
};

// The genes of `recipe` into out[0, dim): from `base`, and `partner` for an isoline child,
// whose genes are clipped to [lower, upper] (which it needs; null otherwise). `out` may alias
// `base` only for a child that is not an isoline child.
void rebuild_child(const ChildRecipe& recipe, const float* base, const float* partner, size_t dim,
                   const float* lower, const float* upper, float* out);

}  // namespace qdfleet
