#include <gtest/gtest.h>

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

}  // namespace
}  // namespace qdfleet
