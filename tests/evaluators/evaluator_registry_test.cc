#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "common/config_error.h"
#include "common/tasks/task_table.h"
#include "worker/evaluators/evaluator_registry.h"

namespace qdfleet {
namespace {

// The worker side of every row of the task table: an evaluator whose shapes are the spec's.
TEST(EvaluatorRegistry, EveryTaskOfTheTableHasAnEvaluatorOfItsSpecsShape) {
  for (const TaskRow& row : task_table()) {
    config::TaskConfig c;
    c.set_name(row.name);
    const TaskSpec spec = make_task_spec(c);
    const std::unique_ptr<Evaluator> evaluator = make_evaluator(c);
    ASSERT_NE(evaluator, nullptr) << row.name;
    EXPECT_EQ(evaluator->genotype_dim(), spec.genotype_dim) << row.name;
    EXPECT_EQ(evaluator->descriptor_dim(), spec.descriptor_dim) << row.name;
  }
}

TEST(EvaluatorRegistry, UnknownTaskAndBadParametersAreConfigErrors) {
  config::TaskConfig t;
  t.set_name("no_such_task");
  EXPECT_THROW(make_evaluator(t), ConfigError);
  t.set_name("arm");
  t.mutable_arm()->set_dof(0);
  EXPECT_THROW(make_evaluator(t), ConfigError);
}

// The benchmarks' evaluator: every task's shapes, results a pure function of the genotype's
// bits and the seed, in the task's bounds, every episode at full length.
TEST(NullEvaluator, HasTheTasksShapesAndAnswersAPureFunctionOfGenotypeAndSeed) {
  for (const TaskRow& row : task_table()) {
    config::TaskConfig c;
    c.set_name(row.name);
    const TaskSpec spec = make_task_spec(c);
    const std::unique_ptr<Evaluator> e = make_null_evaluator(c);
    ASSERT_EQ(e->genotype_dim(), spec.genotype_dim) << row.name;
    ASSERT_EQ(e->descriptor_dim(), spec.descriptor_dim) << row.name;
    EXPECT_EQ(e->runs_episodes(), spec.episode_length > 0) << row.name;
    const int g = spec.genotype_dim, d = spec.descriptor_dim, n = 4;
    // Candidates 0 and 1 equal, 2 one bit off in its last gene, 3 equal to 0 with another seed.
    std::vector<float> x(static_cast<size_t>(n) * g, 0.25f);
    uint32_t bits;
    std::memcpy(&bits, &x[3 * g - 1], sizeof bits);
    bits ^= 1u;
    std::memcpy(&x[3 * g - 1], &bits, sizeof bits);
    const std::vector<int64_t> seeds = {7, 7, 7, 8};
    std::vector<double> f(n), desc(static_cast<size_t>(n) * d);
    std::vector<uint8_t> valid(n);
    std::vector<int32_t> steps(n, -1);
    e->evaluate(x.data(), n, seeds.data(), f.data(), desc.data(), valid.data(), steps.data());
    EXPECT_EQ(f[0], f[1]) << row.name;
    EXPECT_NE(f[0], f[2]) << row.name;
    EXPECT_NE(f[0], f[3]) << row.name;
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(valid[i], 1);
      EXPECT_EQ(steps[i], spec.episode_length) << row.name;
      EXPECT_GE(f[i] + spec.qd_offset, 0.0) << row.name;
      EXPECT_LT(f[i] + spec.qd_offset, 1.0) << row.name;
      for (int k = 0; k < d; ++k) {
        EXPECT_GE(desc[i * d + k], spec.descriptor_lower[k]) << row.name;
        EXPECT_LE(desc[i * d + k], spec.descriptor_upper[k]) << row.name;
      }
    }
    for (int k = 0; k < d; ++k) EXPECT_EQ(desc[k], desc[d + k]) << row.name;
  }
}

}  // namespace
}  // namespace qdfleet
