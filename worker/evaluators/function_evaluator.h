// The benchmark functions (common/tasks/function_tasks.h) as a worker evaluates them: no
// episodes, no noise; a candidate is invalid only when its fitness or descriptor is not
// finite.
#pragma once

#include "common/tasks/function_tasks.h"
#include "proto/config.pb.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

class FunctionEvaluator final : public Evaluator {
 public:
  // Throws ConfigError as function_task_spec does.
  explicit FunctionEvaluator(const config::TaskConfig& task);
  int genotype_dim() const override { return dim_; }
  int descriptor_dim() const override { return function_.descriptor_dim; }
  void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness, double* descriptors,
                uint8_t* valid, int32_t* steps) override;

 private:
  FunctionTaskInfo function_;
  int dim_;
};

}  // namespace qdfleet
