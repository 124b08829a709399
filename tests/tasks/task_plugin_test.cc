// Task plugins: the example plugin's spec and evaluations against its definition, and every
// way a plugin can be refused or misbehave (tests/plugins/faulty_task_plugin.cc).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "common/config_error.h"
#include "common/tasks/task_plugin.h"
#include "common/tasks/task_table.h"
#include "tests/tasks/config_error_message.h"
#include "worker/evaluators/evaluator_registry.h"

namespace qdfleet {
namespace {

const std::string kExample = QD_BINARY_DIR "/libexample_rastrigin.so";
const std::string kPlugins = QD_BINARY_DIR "/test_plugins/";

config::TaskConfig plugin_task(const std::string& name, const std::string& parameters) {
  config::TaskConfig c;
  c.set_name(name);
  c.mutable_plugin()->set_parameters(parameters);
  return c;
}

struct Results {
  std::vector<double> fitness, descriptors;
  std::vector<uint8_t> valid;
  std::vector<int32_t> steps;
};

Results evaluate(Evaluator& e, const std::vector<float>& genotypes, const std::vector<int64_t>& seeds) {
  const int n = static_cast<int>(seeds.size());
  Results r{std::vector<double>(n), std::vector<double>(n * e.descriptor_dim()), std::vector<uint8_t>(n),
            std::vector<int32_t>(n)};
  e.evaluate(genotypes.data(), n, seeds.data(), r.fitness.data(), r.descriptors.data(), r.valid.data(),
             e.runs_episodes() ? r.steps.data() : nullptr);
  return r;
}

TEST(TaskPlugin, TheExamplePluginDeclaresItsTaskToTheTable) {
  load_task_plugin(kExample);
  load_task_plugin(kExample);  // a second load of the same file is no error
  const TaskRow& row = find_task("example_rastrigin");
  EXPECT_EQ(row.family, TaskFamily::kPlugin);
  EXPECT_EQ(task_key(row), "example_rastrigin@1");
  EXPECT_EQ(task_key(find_task("arm")), "arm");
  const TaskSpec spec = make_task_spec(plugin_task("example_rastrigin", "dimensions=6"));
  EXPECT_EQ(spec.genotype_dim, 6);
  EXPECT_EQ(spec.descriptor_dim, 2);
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(spec.genotype_lower[j], -5.12f);
    EXPECT_EQ(spec.genotype_upper[j], 5.12f);
    EXPECT_EQ(spec.init_lower[j], -5.12f);  // no init bounds: the genotype bounds
    EXPECT_EQ(spec.init_upper[j], 5.12f);
  }
  EXPECT_EQ(spec.descriptor_lower, Eigen::Vector2d(0, 0));
  EXPECT_EQ(spec.descriptor_upper, Eigen::Vector2d(1, 1));
  EXPECT_DOUBLE_EQ(spec.qd_offset, 46.2144 * 6);
  EXPECT_EQ(spec.episode_length, 0);
  config::TaskConfig offset = plugin_task("example_rastrigin", "");
  offset.set_qd_offset(7);
  EXPECT_EQ(make_task_spec(offset).qd_offset, 7);  // the config's offset wins, as for any task
  EXPECT_EQ(make_task_spec(offset).genotype_dim, 10);  // the plugin's default
}

TEST(TaskPlugin, TheExamplePluginEvaluatesRastriginAndItsHalfMeans) {
  load_task_plugin(kExample);
  const std::unique_ptr<Evaluator> e = make_evaluator(plugin_task("example_rastrigin", "dimensions=4"));
  ASSERT_EQ(e->genotype_dim(), 4);
  EXPECT_FALSE(e->runs_episodes());
  const std::vector<float> x = {0, 0, 0, 0, 1.0f, -0.5f, 2.0f, 5.12f};
  const Results r = evaluate(*e, x, {1, 2});
  EXPECT_EQ(r.fitness[0], 0);  // the optimum
  EXPECT_EQ(r.descriptors[0], 0.5);
  EXPECT_EQ(r.descriptors[1], 0.5);
  double f = 40;
  for (int j = 4; j < 8; ++j) f += double{x[j]} * x[j] - 10 * std::cos(2 * 3.14159265358979323846 * x[j]);
  EXPECT_NEAR(r.fitness[1], -f, 1e-9);
  EXPECT_NEAR(r.descriptors[2], ((1.0 - 0.5) / 2 + 5.12) / 10.24, 1e-7);
  EXPECT_NEAR(r.descriptors[3], ((2.0 + 5.12) / 2 + 5.12) / 10.24, 1e-7);
  EXPECT_EQ(r.valid, (std::vector<uint8_t>{1, 1}));
}

TEST(TaskPlugin, NoiseComesFromTheCandidatesSeedAlone) {
  load_task_plugin(kExample);
  const std::unique_ptr<Evaluator> e = make_evaluator(plugin_task("example_rastrigin", "dimensions=2,noise=1"));
  const int n = 2000;
  std::vector<float> x(2 * n, 0.0f);
  std::vector<int64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = 1000 + i;
  const Results a = evaluate(*e, x, seeds);
  const Results b = evaluate(*e, x, seeds);
  EXPECT_EQ(a.fitness, b.fitness);
  double mean = 0, square = 0;
  for (double v : a.fitness) mean += v / n, square += v * v / n;
  EXPECT_NEAR(mean, 0, 0.1);  // 4.5 standard errors
  EXPECT_NEAR(square, 1, 0.15);
}

TEST(TaskPlugin, BadParametersAreTheirPluginsMessage) {
  load_task_plugin(kExample);
  std::string e = config_error([] { make_task_spec(plugin_task("example_rastrigin", "dimensions=1")); });
  EXPECT_NE(e.find("refuses task.plugin.parameters \"dimensions=1\": dimensions must be an integer in [2, 100000]"),
            std::string::npos) << e;
  e = config_error([] { make_task_spec(plugin_task("example_rastrigin", "speed=3")); });
  EXPECT_NE(e.find("unknown parameter 'speed'"), std::string::npos) << e;
  config::TaskConfig arm_options = plugin_task("example_rastrigin", "");
  arm_options.mutable_arm();
  e = config_error([&] { make_task_spec(arm_options); });
  EXPECT_NE(e.find("task.arm: options of a built-in task; 'example_rastrigin' takes task.plugin"), std::string::npos)
      << e;
  e = config_error([] { make_task_spec(plugin_task("arm", "")); });
  EXPECT_NE(e.find("task.plugin: options of a plugin's task; 'arm' is a built-in task"), std::string::npos) << e;
}

TEST(TaskPlugin, LibrariesThatAreNotPluginsOfThisAbiAreRefused) {
  std::string e = config_error([] { load_task_plugin(kPlugins + "libnothing.so"); });
  EXPECT_NE(e.find("libnothing.so: no such file"), std::string::npos) << e;
  const std::string text = testing::TempDir() + "/not_a_library.so";
  std::ofstream(text) << "plain text\n";
  e = config_error([&] { load_task_plugin(text); });
  EXPECT_NE(e.find("cannot load it as a shared library"), std::string::npos) << e;
  e = config_error([] { load_task_plugin(kPlugins + "libfaulty_task_no_entry.so"); });
  EXPECT_NE(e.find("not a qdfleet task plugin (it exports no qdfleet_task_plugin_entry"), std::string::npos) << e;
  e = config_error([] { load_task_plugin(kPlugins + "libfaulty_task_other_abi.so"); });
  EXPECT_NE(e.find("built for task plugin ABI version 999, this program speaks version 1"), std::string::npos) << e;
  e = config_error([] { load_task_plugin(kPlugins + "libfaulty_task_named_arm.so"); });
  EXPECT_NE(e.find("task 'arm' exists already as a built-in task"), std::string::npos) << e;
  e = config_error([] { find_task("faulty_unloaded"); });
  EXPECT_NE(e.find("a plugin's task is known once --plugin LIB loads it"), std::string::npos) << e;
}

TEST(TaskPlugin, AnImpossibleShapeIsRefusedWithTheRuleItBreaks) {
  load_task_plugin(kPlugins + "libfaulty_task.so");
  const std::string e = config_error([] { make_task_spec(plugin_task("faulty", "shape=broken")); });
  EXPECT_NE(e.find("declares an impossible task: descriptor bounds [0.000000, 0.000000] in dimension 1"),
            std::string::npos) << e;
}

// What a misbehaving plugin does to one evaluation: the std::runtime_error's message, or ""
// when the evaluation returns.
std::string failure(const std::string& parameters, Results* results = nullptr) {
  load_task_plugin(kPlugins + "libfaulty_task.so");
  const std::unique_ptr<Evaluator> e = make_evaluator(plugin_task("faulty", parameters));
  const std::vector<float> x = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f, 0.8f};
  try {
    const Results r = evaluate(*e, x, {3, 4});
    if (results) *results = r;
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "";
}

TEST(TaskPlugin, AnEvaluationErrorFailsTheUnitWithThePluginsMessage) {
  const std::string e = failure("fault=error every=4");
  EXPECT_NE(e.find("failed to evaluate 2 candidates: the simulator refused candidate 1"), std::string::npos) << e;
}

TEST(TaskPlugin, ResultsBeyondTheDeclaredShapeFailTheUnit) {
  const std::string e = failure("fault=overrun");
  EXPECT_NE(e.find("wrote more results than 2 candidates of 2 descriptor values have"), std::string::npos) << e;
}

TEST(TaskPlugin, StepCountsBeyondTheEpisodeFailTheUnit) {
  Results r;
  const std::string e = failure("fault=steps every=4");
  EXPECT_NE(e.find("reports 11 steps for candidate 1, outside [0, 10]"), std::string::npos) << e;
  EXPECT_EQ(failure("fault=steps every=5", &r), "");  // no candidate's seed is a multiple of 5
  EXPECT_EQ(r.steps, (std::vector<int32_t>{10, 10}));
}

TEST(TaskPlugin, ANonFiniteFitnessReachesTheWorkerWhichMakesItInvalid) {
  Results r;
  EXPECT_EQ(failure("fault=nan every=3", &r), "");
  EXPECT_TRUE(std::isnan(r.fitness[0]));  // seed 3: the worker's finiteness check refuses it
  EXPECT_FLOAT_EQ(static_cast<float>(r.fitness[1]), -(0.25f + 0.36f + 0.49f + 0.64f));
  EXPECT_EQ(r.descriptors[2], 0.5f);
}

}  // namespace
}  // namespace qdfleet
