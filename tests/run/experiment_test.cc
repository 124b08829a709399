// The whole master/worker loop in one process (memq://), as qd-run runs it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "common/config_error.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "master/run/master.h"
#include "tests/run/in_process_fleet.h"
#include "worker/worker.h"

namespace qdfleet {
namespace {

const char* kConfig = R"(
name: "t"
seed: 5
task { name: "arm" arm { dof: 12 } }
archive { grid { shape: [16, 16] } }
emitter { map_elites { batch_size: 64 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 2000 }
output { checkpoint_every: 0 }
)";

using RunResult = InProcessRun;

RunResult run_embedded(Experiment& e, int threads, int unit_size = 0) {
  e.config.mutable_scheduler()->set_unit_size(unit_size);
  return run_in_process(e, threads);
}

void expect_same_archive(const checkpoint::Archive& a, const checkpoint::Archive& b) {
  ASSERT_EQ(a.filled_cells_size(), b.filled_cells_size());
  for (int i = 0; i < a.filled_cells_size(); ++i) ASSERT_EQ(a.filled_cells(i), b.filled_cells(i));
  for (int i = 0; i < a.fitness_size(); ++i) ASSERT_EQ(a.fitness(i), b.fitness(i));
  ASSERT_EQ(a.descriptors_size(), b.descriptors_size());
  for (int i = 0; i < a.descriptors_size(); ++i) ASSERT_EQ(a.descriptors(i), b.descriptors(i));
  ASSERT_EQ(a.genotypes_size(), b.genotypes_size());
  for (int i = 0; i < a.genotypes_size(); ++i) ASSERT_EQ(a.genotypes(i), b.genotypes(i));
}

TEST(EmbeddedRun, SpendsExactlyTheBudgetAndFillsCells) {
  Experiment e = Experiment::create(parse_config_text(kConfig, "test"));
  const RunResult r = run_embedded(e, 2);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.summary.evaluations, 2000u);
  EXPECT_EQ(r.checkpoint.evaluations(), 2000u);
  EXPECT_EQ(r.summary.generations, 32u);  // ceil(2000 / 64), the last one truncated
  EXPECT_TRUE(r.summary.completed);
  EXPECT_GT(r.summary.metrics.coverage, 20.0);
  EXPECT_EQ(r.checkpoint.archive().filled_cells_size(), r.summary.metrics.filled);
}

TEST(EmbeddedRun, ArchiveIsIndependentOfThreadsAndUnitSize) {
  Experiment a = Experiment::create(parse_config_text(kConfig, "test"));
  Experiment b = Experiment::create(parse_config_text(kConfig, "test"));
  Experiment c = Experiment::create(parse_config_text(kConfig, "test"));
  const RunResult ra = run_embedded(a, 1);
  const RunResult rb = run_embedded(b, 3, 7);
  const RunResult rc = run_embedded(c, 2, 1);
  expect_same_archive(ra.checkpoint.archive(), rb.checkpoint.archive());
  expect_same_archive(ra.checkpoint.archive(), rc.checkpoint.archive());
}

TEST(EmbeddedRun, TheMastersThreadEvaluatingAndPollingThreadsGiveTheSameArchive) {
  Experiment a = Experiment::create(parse_config_text(kConfig, "test"));
  const RunResult reference = run_embedded(a, 2);
  // No pool thread at all (qd-run --workers 1), one beside it (--workers 2), three that poll.
  for (const int pool : {0, 1, 3}) {
    Experiment e = Experiment::create(parse_config_text(kConfig, "test"));
    const RunResult r = run_in_process(e, pool, true, HandOffs{true, pool == 3 ? 300 : 0});
    EXPECT_EQ(r.exit_code, 0) << pool;
    EXPECT_EQ(r.summary.evaluations, 2000u);
    expect_same_archive(reference.checkpoint.archive(), r.checkpoint.archive());
  }
}

TEST(EmbeddedRun, AnotherSeedGivesAnotherArchive) {
  Experiment a = Experiment::create(parse_config_text(kConfig, "test"));
  auto cfg = parse_config_text(kConfig, "test");
  cfg.set_seed(6);
  Experiment b = Experiment::create(cfg);
  const RunResult ra = run_embedded(a, 1);
  const RunResult rb = run_embedded(b, 1);
  EXPECT_NE(ra.checkpoint.archive().fitness(0), rb.checkpoint.archive().fitness(0));
}

TEST(EmbeddedRun, ResumeContinuesToTheSameArchiveAsAnUninterruptedRun) {
  Experiment full = Experiment::create(parse_config_text(kConfig, "test"));
  const RunResult rf = run_embedded(full, 2);

  auto cfg = parse_config_text(kConfig, "test");
  cfg.mutable_budget()->set_max_evaluations(900);  // stop mid-way, mid-generation budget
  Experiment first = Experiment::create(cfg);
  const RunResult r1 = run_embedded(first, 2);
  ASSERT_EQ(r1.checkpoint.evaluations(), 900u);

  // 900 is not a multiple of 64: the resumed run's generations are aligned differently, so
  // resume from a generation boundary instead.
  cfg.mutable_budget()->set_max_evaluations(0);
  cfg.mutable_budget()->set_max_generations(10);
  Experiment part = Experiment::create(cfg);
  const RunResult rp = run_embedded(part, 2);
  ASSERT_EQ(rp.checkpoint.generation(), 10u);
  config::ExperimentConfig overlay =
      parse_config_text("budget { max_evaluations: 2000 max_generations: 0 }", "set");
  Experiment resumed = Experiment::resume(rp.checkpoint, overlay);
  EXPECT_EQ(resumed.epoch, 1u);
  const RunResult rr = run_embedded(resumed, 3);
  EXPECT_EQ(rr.checkpoint.evaluations(), 2000u);
  EXPECT_EQ(rr.checkpoint.epoch(), 1u);
  expect_same_archive(rf.checkpoint.archive(), rr.checkpoint.archive());
}

TEST(EmbeddedRun, ResumeRefusesToChangeTheSearch) {
  Experiment e = Experiment::create(parse_config_text(kConfig, "test"));
  const RunResult r = run_embedded(e, 1);
  EXPECT_THROW(Experiment::resume(r.checkpoint, parse_config_text("seed: 9", "set")), ConfigError);
  EXPECT_THROW(Experiment::resume(r.checkpoint, parse_config_text("task { arm { dof: 3 } }", "set")),
               ConfigError);
}

}  // namespace
}  // namespace qdfleet

namespace qdfleet {
namespace {

TEST(EmbeddedRun, AsynchronousModeSpendsExactlyTheBudget) {
  auto cfg = parse_config_text(kConfig, "test");
  cfg.mutable_scheduler()->set_mode(config::SchedulerConfig::ASYNCHRONOUS);
  cfg.mutable_scheduler()->set_async_batches_in_flight(3);
  Experiment e = Experiment::create(cfg);
  const RunResult r = run_embedded(e, 3, 16);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.summary.evaluations, 2000u);
  EXPECT_EQ(r.checkpoint.evaluations(), 2000u);
  EXPECT_EQ(r.summary.generations, 32u);  // batches, the last one cut to the budget
  EXPECT_GT(r.summary.metrics.coverage, 20.0);
}

TEST(EmbeddedRun, AsynchronousModeStopsAtMaxGenerations) {
  auto cfg = parse_config_text(kConfig, "test");
  cfg.mutable_scheduler()->set_mode(config::SchedulerConfig::ASYNCHRONOUS);
  cfg.mutable_scheduler()->set_async_batches_in_flight(3);
  cfg.mutable_budget()->set_max_evaluations(0);
  cfg.mutable_budget()->set_max_generations(10);
  Experiment e = Experiment::create(cfg);
  const RunResult r = run_embedded(e, 3, 16);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.summary.generations, 10u);
  EXPECT_EQ(r.summary.evaluations, 640u);  // 10 whole batches of 64
}

}  // namespace
}  // namespace qdfleet
