#include "common/tasks/task_spec.h"

#include <map>

#include "common/config_error.h"
#include "common/tasks/robot_tasks.h"

namespace qdfleet {

namespace {

TaskSpec arm_spec(const config::TaskConfig& config) {
  const config::ArmTask& arm = config.arm();
  if (arm.dof() < 1 || arm.dof() > 100000)
    throw ConfigError("task.arm.dof must be in [1, 100000], got " + std::to_string(arm.dof()));
  if (!(arm.genotype_noise() >= 0) || !(arm.fitness_noise() >= 0) ||
      !(arm.descriptor_noise() >= 0))
    throw ConfigError("task.arm noise standard deviations must be >= 0");
  TaskSpec spec;
  spec.name = "arm";
  spec.genotype_dim = static_cast<int>(arm.dof());
  spec.genotype_lower = Eigen::VectorXf::Zero(spec.genotype_dim);
  spec.genotype_upper = Eigen::VectorXf::Ones(spec.genotype_dim);
  spec.descriptor_dim = 2;
  spec.descriptor_lower = Eigen::VectorXd::Zero(2);
  spec.descriptor_upper = Eigen::VectorXd::Ones(2);
  // fitness = -std(x) lies in [-0.5, 0]; offset 1 makes the QD score the sum of (1 - std),
  // the quantity the MEMES paper reports.
  spec.qd_offset = 1.0;
  return spec;
}

using SpecFactory = std::function<TaskSpec(const config::TaskConfig&)>;

const std::map<std::string, SpecFactory>& registry() {
  static const std::map<std::string, SpecFactory> tasks = {
      {"arm", arm_spec},
      {"ant_omni", robot_task_spec},
      {"ant_uni", robot_task_spec},
      {"anttrap", robot_task_spec},
      {"walker2d_uni", robot_task_spec},
      {"halfcheetah_uni", robot_task_spec},
      {"hexapod_omni", robot_task_spec},
      {"humanoidtrap", robot_task_spec},
  };
  return tasks;
}

}  // namespace

std::vector<std::string> task_names() {
  std::vector<std::string> names;
  for (const auto& [name, factory] : registry()) names.push_back(name);
  return names;
}

TaskSpec make_task_spec(const config::TaskConfig& config) {
  const auto it = registry().find(config.name());
  if (it == registry().end()) {
    std::string known;
    for (const auto& n : task_names()) known += (known.empty() ? "" : ", ") + n;
    throw ConfigError("unknown task '" + config.name() + "' (known: " + known + ")");
  }
  TaskSpec spec = it->second(config);
  if (config.has_qd_offset()) spec.qd_offset = config.qd_offset();
  return spec;
}

}  // namespace qdfleet
