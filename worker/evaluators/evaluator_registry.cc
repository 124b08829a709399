#include "worker/evaluators/evaluator_registry.h"

#include <stdexcept>

#include "common/tasks/task_table.h"
#include "worker/evaluators/arm_evaluator.h"
#include "worker/evaluators/external_evaluator.h"
#include "worker/evaluators/function_evaluator.h"
#include "worker/evaluators/null_evaluator.h"
#include "worker/evaluators/plugin_evaluator.h"
#include "worker/evaluators/robot_evaluator.h"

namespace qdfleet {

std::unique_ptr<Evaluator> make_evaluator(const config::TaskConfig& config) {
  if (config.has_external()) return make_external_evaluator(config);
  const TaskRow& task = find_task(config.name());
  make_task_spec(config);
  switch (task.family) {
    case TaskFamily::kArm: return std::make_unique<ArmEvaluator>(config.arm());
    case TaskFamily::kRobot: return std::make_unique<RobotEvaluator>(config);
    case TaskFamily::kFunction: return std::make_unique<FunctionEvaluator>(config);
    case TaskFamily::kPlugin: return std::make_unique<PluginEvaluator>(config);
  }
  throw std::logic_error("make_evaluator: task family without an evaluator");
}

std::unique_ptr<Evaluator> make_null_evaluator(const config::TaskConfig& config) {
  return std::make_unique<NullEvaluator>(make_task_spec(config));
}

}  // namespace qdfleet
