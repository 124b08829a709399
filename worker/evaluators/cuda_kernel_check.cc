// What cuda_evaluator.h says about tasks and the --device option, in every build.
#include "common/config_error.h"
#include "common/tasks/task_table.h"
#include "worker/evaluators/cuda_evaluator.h"

namespace qdfleet {

std::string cuda_kernel_missing(const config::TaskConfig& config) {
  if (config.has_external()) return "an external task has no CUDA kernel";
  const TaskRow* row = lookup_task(config.name());
  if (row == nullptr) return "unknown task '" + config.name() + "'";
  if (row->family == TaskFamily::kFunction) return "";
  if (row->family == TaskFamily::kArm) {
    const config::ArmTask& arm = config.arm();
    if (arm.genotype_noise() > 0 || arm.fitness_noise() > 0 || arm.descriptor_noise() > 0)
      return "the noisy arm (task.arm.*_noise > 0) has no CUDA kernel";
    return "";
  }
  return "task '" + config.name() + "' has no CUDA kernel (only the arm and the benchmark functions have)";
}

bool cuda_device_option(const std::string& value) {
  if (value == "cpu") return false;
  if (value != "cuda") throw ConfigError("--device must be cpu or cuda, got '" + value + "'");
  const std::string unavailable = cuda_unavailable();
  if (!unavailable.empty()) throw ConfigError("--device cuda: " + unavailable);
  return true;
}

}  // namespace qdfleet
