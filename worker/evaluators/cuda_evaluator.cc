// cuda_evaluator.h in a build with a CUDA toolkit.
#include "worker/evaluators/cuda_evaluator.h"

#include <algorithm>
#include <cmath>

#include "common/config_error.h"
#include "common/tasks/function_tasks.h"
#include "common/tasks/task_spec.h"
#include "worker/evaluators/cuda_kernels.h"

namespace qdfleet {
namespace {

class CudaEvaluator final : public Evaluator {
 public:
  CudaEvaluator(int genotype_dim, cuda::Kernel kernel) : dim_(genotype_dim), kernel_(kernel) {}
  int genotype_dim() const override { return dim_; }
  int descriptor_dim() const override { return 2; }
  void evaluate(const float* genotypes, int count, const int64_t* /*seeds*/, double* fitness, double* descriptors,
                uint8_t* valid, int32_t* steps) override {
    if (steps != nullptr) std::fill(steps, steps + count, 0);  // no episodes
    batch_.run(kernel_, genotypes, count, dim_, fitness, descriptors);
    for (int i = 0; i < count; ++i)
      valid[i] = std::isfinite(fitness[i]) && std::isfinite(descriptors[2 * i]) && std::isfinite(descriptors[2 * i + 1]);
  }

 private:
  int dim_;
  cuda::Kernel kernel_;
  cuda::DeviceBatch batch_;
};

}  // namespace

bool cuda_built() { return true; }

std::string cuda_unavailable() { return cuda::device_unavailable(); }

std::unique_ptr<Evaluator> make_cuda_evaluator(const config::TaskConfig& config) {
  const std::string missing = cuda_kernel_missing(config);
  if (!missing.empty()) throw ConfigError(missing);
  const TaskSpec spec = make_task_spec(config);
  const std::string unavailable = cuda_unavailable();
  if (!unavailable.empty()) throw ConfigError(unavailable);
  cuda::Kernel kernel;
  if (const FunctionTaskInfo* function = find_function_task(config.name()))
    kernel.function = function->id;
  else
    kernel.arm = true;
  return std::make_unique<CudaEvaluator>(spec.genotype_dim, kernel);
}

}  // namespace qdfleet
