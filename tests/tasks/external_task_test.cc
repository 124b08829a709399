// External tasks (common/tasks/external_task.h): the shape a config declares, the rules it
// must keep, and the registry of their evaluators (worker/evaluators/external_evaluator.h),
// with the start-up check that catches a function returning the wrong shapes.
#include <gtest/gtest.h>

#include <google/protobuf/text_format.h>

#include <cmath>
#include <stdexcept>

#include "common/config_error.h"
#include "common/tasks/task_spec.h"
#include "common/tasks/task_table.h"
#include "tests/tasks/config_error_message.h"
#include "worker/evaluators/evaluator_registry.h"
#include "worker/evaluators/external_evaluator.h"

namespace qdfleet {
namespace {

config::TaskConfig task(const std::string& text) {
  config::TaskConfig c;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &c)) << text;
  return c;
}

const char* kSphere =
    R"(name: "py_sphere" external { genotype_dim: 3 genotype_lower: -5 genotype_upper: 5
       descriptor_lower: [0, 0] descriptor_upper: [1, 2] })";

TEST(ExternalTask, TheConfigDeclaresTheShape) {
  const TaskSpec s = make_task_spec(task(kSphere));
  EXPECT_EQ(s.name, "py_sphere");
  EXPECT_EQ(s.genotype_dim, 3);
  EXPECT_EQ(s.genotype_lower, Eigen::VectorXf::Constant(3, -5));
  EXPECT_EQ(s.init_upper, Eigen::VectorXf::Constant(3, 5));  // initial range: the bounds
  EXPECT_EQ(s.descriptor_dim, 2);
  EXPECT_EQ(s.descriptor_upper[1], 2.0);
  EXPECT_EQ(s.episode_length, 0);
  EXPECT_EQ(task_key(task(kSphere)), "py_sphere@1");

  const TaskSpec t = make_task_spec(task(
      R"(name: "walker" qd_offset: 10 external { version: "2b" genotype_dim: 2 init_lower: [-1, -2]
         init_upper: [1, 2] descriptor_lower: 0 descriptor_upper: 1 episode_length: 100 })"));
  EXPECT_TRUE(std::isinf(t.genotype_lower[0]) && std::isinf(t.genotype_upper[1]));  // unbounded
  EXPECT_EQ(t.init_lower[1], -2.0f);
  EXPECT_EQ(t.qd_offset, 10.0);
  EXPECT_EQ(t.episode_length, 100);
  EXPECT_EQ(task_key(task(R"(name: "walker" external { version: "2b" })")), "walker@2b");
}

TEST(ExternalTask, AnImpossibleShapeIsRefusedByField) {
  const auto refusal = [](const std::string& external) {
    return config_error([&] { make_task_spec(task("name: \"t\" external { " + external + " }")); });
  };
  const std::string box = " descriptor_lower: 0 descriptor_upper: 1";
  EXPECT_NE(refusal("genotype_dim: 0 genotype_lower: 0 genotype_upper: 1" + box).find("genotype_dim: 0"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 3 genotype_lower: [0, 0] genotype_upper: 1" + box)
                .find("genotype_lower: 2 values for a genotype of 3 genes"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 2 genotype_lower: 1 genotype_upper: 1" + box).find("(lower < upper)"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 2" + box).find("give init_lower and init_upper when the genotype is unbounded"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 2 init_lower: 0" + box).find("both init_lower and init_upper"), std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 2 genotype_lower: 0 genotype_upper: 1 descriptor_lower: [0, 0] "
                    "descriptor_upper: 1")
                .find("(2 and 1 given)"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 2 genotype_lower: 0 genotype_upper: 1 descriptor_lower: 0 descriptor_upper: inf")
                .find("finite, lower < upper"),
            std::string::npos);
  // Finite bounds whose width is not: no uniform draw or cell width exists.
  EXPECT_NE(refusal("genotype_dim: 1 genotype_lower: -3e38 genotype_upper: 3e38" + box).find("initial range"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 1 genotype_lower: 0 genotype_upper: 1 descriptor_lower: -1e308 "
                    "descriptor_upper: 1e308")
                .find("finite, lower < upper"),
            std::string::npos);
  EXPECT_NE(refusal("version: \"\" genotype_dim: 1 genotype_lower: 0 genotype_upper: 1" + box).find("version"),
            std::string::npos);
  EXPECT_NE(refusal("genotype_dim: 1 genotype_lower: 0 genotype_upper: 1 episode_length: -1" + box)
                .find("episode_length: -1"),
            std::string::npos);
}

TEST(ExternalTask, ItNeedsANameOfItsOwnAndNoOtherTasksOptions) {
  const std::string shape = " external { genotype_dim: 1 genotype_lower: 0 genotype_upper: 1 descriptor_lower: 0 "
                            "descriptor_upper: 1 }";
  EXPECT_NE(config_error([&] { make_task_spec(task("name: \"arm\"" + shape)); }).find("is a built-in task"),
            std::string::npos);
  EXPECT_NE(config_error([&] { make_task_spec(task("name: \"x\" arm { }" + shape)); }).find("set only task.external"),
            std::string::npos);
  EXPECT_NE(config_error([&] { make_task_spec(task("name: \"x@2\"" + shape)); }).find("task.external.version"),
            std::string::npos);
  EXPECT_NE(config_error([&] { make_task_spec(task(shape)); }).find("task.name: an external task needs a name"),
            std::string::npos);
}

// An evaluator of the declared shape, whose results are a function of the genotype.
class FirstGenes final : public Evaluator {
 public:
  explicit FirstGenes(const TaskSpec& spec, bool fail) : spec_(spec), fail_(fail) {}
  int genotype_dim() const override { return spec_.genotype_dim; }
  int descriptor_dim() const override { return spec_.descriptor_dim; }
  void evaluate(const float* genotypes, int count, const int64_t*, double* fitness, double* descriptors,
                uint8_t* valid, int32_t*) override {
    if (fail_) throw std::runtime_error("descriptors has shape (4,), expected (4, 2)");
    for (int i = 0; i < count; ++i) {
      fitness[i] = genotypes[i * spec_.genotype_dim];
      for (int k = 0; k < spec_.descriptor_dim; ++k) descriptors[i * spec_.descriptor_dim + k] = 0.5;
      valid[i] = 1;
    }
  }

 private:
  TaskSpec spec_;
  bool fail_;
};

TEST(ExternalEvaluators, AWorkerEvaluatesOnlyTheKeysRegisteredInItsProcess) {
  const config::TaskConfig sphere = task(kSphere);
  EXPECT_NE(config_error([&] { make_evaluator(sphere); }).find("task 'py_sphere@1' is external"), std::string::npos);
  register_external_evaluator("py_sphere@1", [](const TaskSpec& s) { return std::make_unique<FirstGenes>(s, false); });
  EXPECT_NE(config_error([] { register_external_evaluator("py_sphere@1", {}); }).find("has an evaluator already"),
            std::string::npos);
  EXPECT_EQ(external_task_keys(), std::vector<std::string>{"py_sphere@1"});
  std::unique_ptr<Evaluator> e = make_evaluator(sphere);
  const float genotypes[] = {0.25f, 1, 1, -3, 1, 1};
  const int64_t seeds[] = {1, 2};
  double fitness[2], descriptors[4];
  uint8_t valid[2];
  e->evaluate(genotypes, 2, seeds, fitness, descriptors, valid, nullptr);
  EXPECT_EQ(fitness[0], 0.25);
  EXPECT_EQ(fitness[1], -3.0);
  EXPECT_NO_THROW(check_external_evaluator(sphere));
  // Another version is another task.
  EXPECT_NE(config_error([] { make_evaluator(task(R"(name: "py_sphere" external { version: "2" genotype_dim: 1
                          genotype_lower: 0 genotype_upper: 1 descriptor_lower: 0 descriptor_upper: 1 })"));
                        }).find("'py_sphere@2' is external"),
            std::string::npos);
  unregister_external_evaluator("py_sphere@1");
  EXPECT_TRUE(external_task_keys().empty());
  EXPECT_NE(config_error([] { register_external_evaluator("no_version", {}); }).find("\"name@version\""),
            std::string::npos);
  EXPECT_NE(config_error([] { register_external_evaluator("arm@1", {}); }).find("a built-in or plugin task"),
            std::string::npos);
}

TEST(ExternalEvaluators, TheStartUpCheckTurnsAFailingFunctionIntoAConfigError) {
  register_external_evaluator("py_sphere@1", [](const TaskSpec& s) { return std::make_unique<FirstGenes>(s, true); });
  const std::string e = config_error([] { check_external_evaluator(task(kSphere)); });
  unregister_external_evaluator("py_sphere@1");
  EXPECT_NE(e.find("task 'py_sphere@1': the evaluation fails on 4 genotypes from its initial range: descriptors has "
                   "shape (4,), expected (4, 2)"),
            std::string::npos)
      << e;
}

}  // namespace
}  // namespace qdfleet
