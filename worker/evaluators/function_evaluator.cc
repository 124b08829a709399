#include "worker/evaluators/function_evaluator.h"

#include <algorithm>
#include <cmath>

namespace qdfleet {

FunctionEvaluator::FunctionEvaluator(const config::TaskConfig& task)
    : function_(*find_function_task(function_task_spec(task).name)),
      dim_(static_cast<int>(task.function().dimensions())) {}

void FunctionEvaluator::evaluate(const float* genotypes, int count, const int64_t* /*seeds*/, double* fitness,
                                 double* descriptors, uint8_t* valid, int32_t* steps) {
  if (steps != nullptr) std::fill(steps, steps + count, 0);  // no episodes
  const int d = function_.descriptor_dim;
  for (int i = 0; i < count; ++i) {
    double* descriptor = descriptors + static_cast<size_t>(i) * d;
    fitness[i] = function_.evaluate(genotypes + static_cast<size_t>(i) * dim_, dim_, descriptor);
    valid[i] = std::isfinite(fitness[i]) && std::all_of(descriptor, descriptor + d, [](double v) { return std::isfinite(v); });
  }
}

}  // namespace qdfleet
