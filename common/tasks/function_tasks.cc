#include "common/tasks/function_tasks.h"

#include <cmath>
#include <limits>

#include "common/config_error.h"

namespace qdfleet {

namespace {

using namespace function_math;

void linear_projection_shape(int n, TaskSpec& spec) {
  const float inf = std::numeric_limits<float>::infinity();
  spec.genotype_lower = Eigen::VectorXf::Constant(n, -inf);
  spec.genotype_upper = Eigen::VectorXf::Constant(n, inf);
  spec.init_lower = Eigen::VectorXf::Constant(n, static_cast<float>(-kBound));
  spec.init_upper = Eigen::VectorXf::Constant(n, static_cast<float>(kBound));
  spec.descriptor_lower = Eigen::VectorXd::Constant(2, -kBound * n / 2);
  spec.descriptor_upper = Eigen::VectorXd::Constant(2, kBound * n / 2);
  spec.qd_offset = 0;  // the fitness is already >= 0 in the box (pyribs' QD score)
}

void qdax_unit_box_shape(int n, TaskSpec& spec, double worst_per_gene) {
  spec.genotype_lower = Eigen::VectorXf::Zero(n);
  spec.genotype_upper = Eigen::VectorXf::Ones(n);
  spec.init_lower = spec.genotype_lower;
  spec.init_upper = spec.genotype_upper;
  spec.descriptor_lower = Eigen::VectorXd::Zero(2);
  spec.descriptor_upper = Eigen::VectorXd::Ones(2);
  spec.qd_offset = worst_per_gene * n;
}

// The offsets make the worst fitness of the box non-negative: 25 a gene for the sphere
// (x = +-5), 10 + 30.36 a gene for Rastrigin (max of x^2 - 10 cos(2 pi x) on [-5, 5], at
// x = -4.523, rounded up) and 10 + 52.47 for the shifted one (at x - 2.048 = -6.533).
void sphere_qdax_shape(int n, TaskSpec& spec) { qdax_unit_box_shape(n, spec, 25); }
void rastrigin_qdax_shape(int n, TaskSpec& spec) { qdax_unit_box_shape(n, spec, 40.36); }

void rastrigin_proj_qdax_shape(int n, TaskSpec& spec) {
  linear_projection_shape(n, spec);
  spec.descriptor_lower = Eigen::VectorXd::Constant(2, -kBound);
  spec.descriptor_upper = Eigen::VectorXd::Constant(2, kBound);
  spec.qd_offset = 62.47 * n;
}

std::vector<FunctionTaskInfo> make_table() {
  return {
      {"sphere", 2, sphere_lp, linear_projection_shape, Function::kSphere},
      {"rastrigin", 2, rastrigin_lp, linear_projection_shape, Function::kRastrigin},
      {"sphere_qdax", 2, sphere_qdax, sphere_qdax_shape, Function::kSphereQdax},
      {"rastrigin_qdax", 2, rastrigin_qdax, rastrigin_qdax_shape, Function::kRastriginQdax},
      {"rastrigin_proj_qdax", 2, rastrigin_proj_qdax, rastrigin_proj_qdax_shape, Function::kRastriginProjQdax},
  };
}

}  // namespace

const std::vector<FunctionTaskInfo>& function_tasks() {
  static const std::vector<FunctionTaskInfo> table = make_table();
  return table;
}

const FunctionTaskInfo* find_function_task(const std::string& name) {
  for (const FunctionTaskInfo& t : function_tasks())
    if (t.name == name) return &t;
  return nullptr;
}

TaskSpec function_task_spec(const config::TaskConfig& config) {
  const FunctionTaskInfo* info = find_function_task(config.name());
  if (info == nullptr) throw ConfigError("unknown benchmark function '" + config.name() + "'");
  if (config.has_arm() || config.has_robot())
    throw ConfigError("task." + std::string(config.has_arm() ? "arm" : "robot") + ": options of another task; '" +
                      info->name + "' takes task.function");
  const uint32_t n = config.function().dimensions();
  if (n < 2 || n > 1000000)
    throw ConfigError("task.function.dimensions must be in [2, 1000000], got " + std::to_string(n));
  TaskSpec spec;
  spec.name = info->name;
  spec.genotype_dim = static_cast<int>(n);
  spec.descriptor_dim = info->descriptor_dim;
  info->shape(spec.genotype_dim, spec);
  return spec;
}

}  // namespace qdfleet
