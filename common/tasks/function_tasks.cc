#include "common/tasks/function_tasks.h"

#include <cmath>
#include <limits>

#include "common/config_error.h"

namespace qdfleet {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kBound = 5.12;
constexpr double kShift = 0.4 * kBound;  // where the linear-projection optima lie

// A gene as the linear-projection descriptor counts it: itself inside the box, 5.12 / x
// outside, so that leaving the box never moves the descriptor further out.
double clipped(double x) { return std::abs(x) <= kBound ? x : kBound / x; }

void linear_projection(const float* x, int n, double* descriptor) {
  double first = 0, second = 0;
  for (int i = 0; i < n / 2; ++i) first += clipped(x[i]);
  for (int i = n / 2; i < n; ++i) second += clipped(x[i]);
  descriptor[0] = first;
  descriptor[1] = second;
}

double sphere_raw(const float* x, int n) {
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += (x[i] - kShift) * (x[i] - kShift);
  return sum;
}

double rastrigin_term(double x) {
  const double y = x - kShift;
  return y * y - 10 * std::cos(2 * kPi * y);
}

double rastrigin_raw(const float* x, int n) {
  double sum = 10.0 * n;
  for (int i = 0; i < n; ++i) sum += rastrigin_term(x[i]);
  return sum;
}

// 100 at the optimum (raw 0), 0 at the corner x_i = -5.12 (the worst point of the box).
double normalised(double raw, double worst) { return 100 * (1 - raw / worst); }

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

double sphere_lp(const float* x, int n, double* descriptor) {
  linear_projection(x, n, descriptor);
  return normalised(sphere_raw(x, n), n * (-kBound - kShift) * (-kBound - kShift));
}

double rastrigin_lp(const float* x, int n, double* descriptor) {
  linear_projection(x, n, descriptor);
  return normalised(rastrigin_raw(x, n), n * (10 + rastrigin_term(-kBound)));
}

// QDax's standard functions: genes p in [0, 1] read as x = 10 p - 5, the descriptor the
// first two genes.
double qdax_gene(float p) { return 10.0 * p - 5.0; }

double sphere_qdax(const float* p, int n, double* descriptor) {
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += qdax_gene(p[i]) * qdax_gene(p[i]);
  descriptor[0] = p[0];
  descriptor[1] = p[1];
  return -sum;
}

double rastrigin_qdax(const float* p, int n, double* descriptor) {
  double sum = 10.0 * n;
  for (int i = 0; i < n; ++i) {
    const double x = qdax_gene(p[i]);
    sum += x * x - 10 * std::cos(2 * kPi * x);
  }
  descriptor[0] = p[0];
  descriptor[1] = p[1];
  return -sum;
}

// QDax's rastrigin_proj: the shifted Rastrigin, negated, and the means (not sums) of the
// clipped halves.
double rastrigin_proj_qdax(const float* x, int n, double* descriptor) {
  linear_projection(x, n, descriptor);
  descriptor[0] /= n / 2;
  descriptor[1] /= n - n / 2;
  return -rastrigin_raw(x, n);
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
      {"sphere", 2, sphere_lp, linear_projection_shape},
      {"rastrigin", 2, rastrigin_lp, linear_projection_shape},
      {"sphere_qdax", 2, sphere_qdax, sphere_qdax_shape},
      {"rastrigin_qdax", 2, rastrigin_qdax, rastrigin_qdax_shape},
      {"rastrigin_proj_qdax", 2, rastrigin_proj_qdax, rastrigin_proj_qdax_shape},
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
