#include "worker/evaluators/robot_evaluator.h"

#include "common/config_error.h"

#include <stdexcept>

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
                              double* fitness, double* descriptors, uint8_t* valid, int32_t* steps) {
  const int g = genotype_dim(), d = descriptor_dim();
  for (int i = 0; i < count; ++i) {
    const EpisodeResult r = episode_.run(genotypes + static_cast<size_t>(i) * g, seeds[i]);
    valid[i] = r.valid ? 1 : 0;
    if (steps != nullptr) steps[i] = r.valid ? r.steps : 0;
    fitness[i] = r.valid ? r.fitness : 0.0;
    for (int k = 0; k < d; ++k) descriptors[static_cast<size_t>(i) * d + k] = r.valid ? r.descriptor[k] : 0.0;
  }
}

TrajectoryShape RobotEvaluator::trajectory_shape() const {
  const RobotTaskInfo& task = episode_.task();
  if (!robot_task_is_mdp(task)) return {};
  return {task.obs_dim, task.action_dim, episode_.descriptor_dim()};
}

void RobotEvaluator::evaluate_recording(const float* genotypes, int count, const int64_t* seeds,
                                        const float* exploration, double* fitness, double* descriptors, uint8_t* valid,
                                        std::vector<float>& rows, int32_t* steps,
                                        uint8_t* terminated) {
  if (trajectory_shape().empty())
    throw std::logic_error("task " + episode_.task().name + " records no trajectories");
  const int g = genotype_dim(), d = descriptor_dim();
  TrajectoryRecord record;
  for (int i = 0; i < count; ++i) {
    record.rows.swap(rows);
    const size_t before = record.rows.size();
    const EpisodeResult r = episode_.run(genotypes + static_cast<size_t>(i) * g, seeds[i], nullptr, &record,
                                             exploration != nullptr ? exploration[i] : 0.0f);
    record.rows.swap(rows);
    if (!r.valid) rows.resize(before);
    steps[i] = r.valid ? record.steps : 0;
    terminated[i] = r.valid && record.terminated ? 1 : 0;
    valid[i] = r.valid ? 1 : 0;
    fitness[i] = r.valid ? r.fitness : 0.0;
    for (int k = 0; k < d; ++k) descriptors[static_cast<size_t>(i) * d + k] = r.valid ? r.descriptor[k] : 0.0;
  }
}

}  // namespace qdfleet
