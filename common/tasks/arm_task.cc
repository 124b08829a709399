#include "common/tasks/arm_task.h"

#include "common/config_error.h"

namespace qdfleet {

TaskSpec arm_task_spec(const config::TaskConfig& config) {
  if (config.has_robot() || config.has_function())
    throw ConfigError(std::string(config.has_robot() ? "task.robot: options of the robot tasks"
                                                     : "task.function: options of the benchmark functions") +
                      "; task 'arm' takes task.arm");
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
  spec.init_lower = spec.genotype_lower;
  spec.init_upper = spec.genotype_upper;
  spec.descriptor_dim = 2;
  spec.descriptor_lower = Eigen::VectorXd::Zero(2);
  spec.descriptor_upper = Eigen::VectorXd::Ones(2);
  // fitness = -std(x) lies in [-0.5, 0]; offset 1 makes the QD score the sum of (1 - std),
  // the quantity the MEMES paper reports.
  spec.qd_offset = 1.0;
  return spec;
}

}  // namespace qdfleet
