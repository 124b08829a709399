#include <functional>
#include <map>

#include "common/config_error.h"
#include "common/tasks/task_spec.h"
#include "worker/evaluators/arm_evaluator.h"
#include "worker/evaluators/evaluator.h"
#include "worker/evaluators/robot_evaluator.h"

namespace qdfleet {

namespace {

using EvaluatorFactory = std::function<std::unique_ptr<Evaluator>(const config::TaskConfig&)>;

std::unique_ptr<Evaluator> robot(const config::TaskConfig& c) {
  return std::make_unique<RobotEvaluator>(c);
}

const std::map<std::string, EvaluatorFactory>& registry() {
  static const std::map<std::string, EvaluatorFactory> evaluators = {
      {"arm", [](const config::TaskConfig& c) { return std::make_unique<ArmEvaluator>(c.arm()); }},
      {"ant_omni", robot},
      {"ant_uni", robot},
      {"anttrap", robot},
      {"walker2d_uni", robot},
      {"halfcheetah_uni", robot},
      {"hexapod_omni", robot},
      {"humanoidtrap", robot},
  };
  return evaluators;
}

}  // namespace

std::vector<std::string> evaluator_names() {
  std::vector<std::string> names;
  for (const auto& [name, factory] : registry()) names.push_back(name);
  return names;
}

std::unique_ptr<Evaluator> make_evaluator(const config::TaskConfig& config) {
  const auto it = registry().find(config.name());
  if (it == registry().end())
    throw ConfigError("this worker has no evaluator for task '" + config.name() + "'");
  // The task config arrives over the network: the same checks as the master's.
  make_task_spec(config);
  return it->second(config);
}

}  // namespace qdfleet
