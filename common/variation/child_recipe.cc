#include "common/variation/child_recipe.h"

#include <stdexcept>

#include "common/variation/es_noise.h"

namespace qdfleet {

void rebuild_child(const ChildRecipe& recipe, const float* base, const float* partner, size_t dim,
                   const float* lower, const float* upper, float* out) {
  if (!recipe.isoline) {
    perturb(base, dim, recipe.noise_key, recipe.scale, out);
    return;
  }
  if (partner == nullptr || lower == nullptr || upper == nullptr)
    throw std::invalid_argument("rebuild_child: an isoline child needs its partner and the task's bounds");
  isoline_child(base, partner, dim, recipe.noise_key, recipe.iso_element, recipe.scale, recipe.line_element,
                recipe.line_scale, lower, upper, out);
}

}  // namespace qdfleet
