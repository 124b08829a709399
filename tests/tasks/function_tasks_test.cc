// The benchmark functions against their definitions (pyribs' linear projection, QDax's
// standard_functions), computed here independently, and the worker's evaluator of them.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/config_error.h"
#include "common/rng.h"
#include "common/tasks/function_tasks.h"
#include "common/tasks/task_table.h"
#include "worker/evaluators/evaluator_registry.h"

namespace qdfleet {
namespace {

constexpr double kPi = 3.14159265358979323846;

double evaluate(const std::string& name, const std::vector<float>& x, double* descriptor) {
  return find_function_task(name)->evaluate(x.data(), static_cast<int>(x.size()), descriptor);
}

config::TaskConfig task(const std::string& name, int dimensions) {
  config::TaskConfig c;
  c.set_name(name);
  c.mutable_function()->set_dimensions(dimensions);
  return c;
}

TEST(FunctionTasks, LinearProjectionSphereIsNormalisedTo100AtTheShiftedOptimum) {
  double d[2];
  EXPECT_NEAR(evaluate("sphere", std::vector<float>(100, 2.048f), d), 100, 1e-4);
  EXPECT_NEAR(evaluate("sphere", std::vector<float>(100, -5.12f), d), 0, 1e-4);
  // pyribs' normaliser for 100 genes: (-5.12 - 2.048)^2 * 100 = 5138.02.
  std::vector<float> x(100, 0.0f);
  EXPECT_NEAR(evaluate("sphere", x, d), 100 * (1 - 100 * 2.048 * 2.048 / 5138.0224), 1e-6);
  EXPECT_EQ(d[0], 0);
  EXPECT_EQ(d[1], 0);
}

TEST(FunctionTasks, LinearProjectionRastriginIsNormalisedTo100AtTheShiftedOptimum) {
  double d[2];
  EXPECT_NEAR(evaluate("rastrigin", std::vector<float>(100, 2.048f), d), 100, 1e-4);
  EXPECT_NEAR(evaluate("rastrigin", std::vector<float>(100, -5.12f), d), 0, 1e-4);
  // At x = 0: raw = 10 n + n (2.048^2 - 10 cos(2 pi 2.048)), worst = 10 n + n (7.168^2 - 10 cos(2 pi 7.168)).
  const double raw = 1000 + 100 * (2.048 * 2.048 - 10 * std::cos(2 * kPi * 2.048));
  const double worst = 1000 + 100 * (7.168 * 7.168 - 10 * std::cos(2 * kPi * 7.168));
  EXPECT_NEAR(worst, 5645.3, 1.0);  // the CMA-MAE code's value
  EXPECT_NEAR(evaluate("rastrigin", std::vector<float>(100, 0.0f), d), 100 * (1 - raw / worst), 1e-5);
}

TEST(FunctionTasks, TheLinearProjectionSumsEachHalfWithGenesOutsideTheBoxFolded) {
  double d[2];
  // Genes: 1, 10 (-> 0.512), -20 (-> -0.256) | 2, 3
  evaluate("sphere", {1.0f, 10.0f, -20.0f, 2.0f, 3.0f}, d);  // halves of 2 and 3 genes
  EXPECT_NEAR(d[0], 1 + 0.512, 1e-6);
  EXPECT_NEAR(d[1], -0.256 + 2 + 3, 1e-6);
  const TaskSpec spec = make_task_spec(task("sphere", 100));
  EXPECT_EQ(spec.descriptor_lower, Eigen::VectorXd::Constant(2, -256));
  EXPECT_EQ(spec.descriptor_upper, Eigen::VectorXd::Constant(2, 256));
  EXPECT_TRUE(std::isinf(spec.genotype_upper[0]));
  EXPECT_EQ(spec.init_upper[0], 5.12f);
  EXPECT_EQ(spec.qd_offset, 0);
}

TEST(FunctionTasks, QdaxStandardFunctionsReadGenesAsTenTimesMinusFive) {
  double d[2];
  EXPECT_DOUBLE_EQ(evaluate("sphere_qdax", {0.5f, 0.5f, 0.5f}, d), 0);
  EXPECT_NEAR(evaluate("sphere_qdax", {0.0f, 1.0f, 0.6f}, d), -(25 + 25 + 1), 1e-5);
  EXPECT_FLOAT_EQ(static_cast<float>(d[0]), 0.0f);
  EXPECT_FLOAT_EQ(static_cast<float>(d[1]), 1.0f);
  EXPECT_NEAR(evaluate("rastrigin_qdax", {0.5f, 0.5f}, d), 0, 1e-12);
  // x = (1, 0): 10 n + (1 - 10 cos(2 pi)) + (0 - 10 cos(0)).
  EXPECT_NEAR(evaluate("rastrigin_qdax", {0.6f, 0.5f}, d), -(20 + (1 - 10) + (0 - 10)), 1e-4);
  // rastrigin_proj: the shifted Rastrigin, negated; descriptors are the halves' means.
  EXPECT_NEAR(evaluate("rastrigin_proj_qdax", std::vector<float>(4, 2.048f), d), 0, 1e-4);
  evaluate("rastrigin_proj_qdax", {1.0f, 10.0f, 2.0f, 3.0f}, d);
  EXPECT_NEAR(d[0], (1 + 0.512) / 2, 1e-6);
  EXPECT_NEAR(d[1], 2.5, 1e-6);
}

TEST(FunctionTasks, QdOffsetsMakeEveryFitnessOfTheBoxNonNegative) {
  // Random points of the box, and the worst point itself (each gene where its term peaks).
  const std::vector<std::pair<const char*, float>> worst_gene = {
      {"sphere_qdax", 0.0f}, {"rastrigin_qdax", (5 - 4.5229935f) / 10}, {"rastrigin_proj_qdax", 2.048f - 6.5333417f},
      {"sphere", -5.12f}, {"rastrigin", -5.12f}};
  for (const auto& [name, gene] : worst_gene) {
    const TaskSpec spec = make_task_spec(task(name, 6));
    double d[2];
    const double at_worst = evaluate(name, std::vector<float>(6, gene), d) + spec.qd_offset;
    EXPECT_GE(at_worst, 0) << name;
    EXPECT_LT(at_worst, 0.1) << name << ": the offset is the worst fitness, rounded up";
    Rng rng(7);
    double lowest = 1e300;
    for (int k = 0; k < 100000; ++k) {
      std::vector<float> x(6);
      for (float& v : x) v = spec.init_lower[0] + static_cast<float>(rng.uniform()) * (spec.init_upper[0] - spec.init_lower[0]);
      lowest = std::min(lowest, evaluate(name, x, d) + spec.qd_offset);
    }
    EXPECT_GE(lowest, at_worst) << name;
  }
}

TEST(FunctionTasks, TheEvaluatorScoresAsTheTableAndFlagsNonFiniteResults) {
  std::unique_ptr<Evaluator> ev = make_evaluator(task("rastrigin", 4));
  ASSERT_EQ(ev->genotype_dim(), 4);
  const std::vector<float> x = {0.1f, -3.0f, 7.0f, 2.0f, 1.0f, 2.0f, std::nanf(""), 0.0f};
  const int64_t seeds[2] = {1, 2};
  double fitness[2], descriptors[4], d[2];
  uint8_t valid[2];
  int32_t steps[2] = {-1, -1};
  ev->evaluate(x.data(), 2, seeds, fitness, descriptors, valid, steps);
  EXPECT_EQ(fitness[0], evaluate("rastrigin", {x.begin(), x.begin() + 4}, d));
  EXPECT_EQ(descriptors[0], d[0]);
  EXPECT_EQ(descriptors[1], d[1]);
  EXPECT_EQ(valid[0], 1);
  EXPECT_EQ(valid[1], 0);
  EXPECT_EQ(steps[0], 0);
}

TEST(FunctionTasks, BadDimensionsAndOtherTasksOptionsAreConfigErrors) {
  EXPECT_THROW(make_task_spec(task("sphere", 1)), ConfigError);
  EXPECT_THROW(make_task_spec(task("sphere", 2000000)), ConfigError);
  config::TaskConfig c = task("sphere", 10);
  c.mutable_arm()->set_dof(3);
  try {
    make_task_spec(c);
    FAIL() << "accepted task.arm";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("task.function"), std::string::npos) << e.what();
  }
  config::TaskConfig arm;
  arm.mutable_function()->set_dimensions(3);
  EXPECT_THROW(make_task_spec(arm), ConfigError);
}

}  // namespace
}  // namespace qdfleet
