#include "worker/evaluators/robot_evaluator.h"

#include "common/config_error.h"

namespace qdfleet {

namespace {

const RobotTaskInfo& task_of(const config::TaskConfig& config) {
  const RobotTaskInfo* info = find_robot_task(config.name());
  if (info == nullptr) throw ConfigError("unknown physics task '" + config.name() + "'");
  return *info;
}

}  // namespace

RobotEvaluator::RobotEvaluator(const config::TaskConfig& config)
    : episode_(task_of(config), robot_task_params(task_of(config), config)) {}

void RobotEvaluator::evaluate(const float* genotypes, int count, const int64_t* seeds,
                              double* fitness, double* descriptors, uint8_t* valid) {
  const int g = genotype_dim(), d = descriptor_dim();
  for (int i = 0; i < count; ++i) {
    const EpisodeResult r = episode_.run(genotypes + static_cast<size_t>(i) * g, seeds[i]);
    valid[i] = r.valid ? 1 : 0;
    fitness[i] = r.valid ? r.fitness : 0.0;
    for (int k = 0; k < d; ++k) descriptors[static_cast<size_t>(i) * d + k] = r.valid ? r.descriptor[k] : 0.0;
  }
}

}  // namespace qdfleet
