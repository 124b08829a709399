// CMA-ME and CMA-MAE: the rankings each emitter tells its CMA-ES, the annealed thresholds,
// restarts, turns, bad settings and, end to end, the sphere archive they fill.
#include <gtest/gtest.h>

#include <cmath>

#include "master/archive/metrics.h"
#include "master/emitters/cma_me.h"
#include "master/run/memory_estimate.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

// The 4-gene sphere (unbounded genotypes: the samples are the candidates), grid 10 x 10 over
// [-10.24, 10.24]^2 (cells 2.048 wide).
Experiment sphere(const std::string& cma_me, int dimensions = 4, int grid = 10, uint64_t evals = 100000) {
  return Experiment::create(parse_config_text(
      "name: \"t\" seed: 5 task { name: \"sphere\" function { dimensions: " + std::to_string(dimensions) +
          " } } archive { grid { shape: [" + std::to_string(grid) + ", " + std::to_string(grid) +
          "] } } emitter { cma_me { " + cma_me + " } } budget { max_evaluations: " + std::to_string(evals) +
          " } output { checkpoint_every: 0 }",
      "test"));
}

// Evaluations of n candidates with these fitnesses, each at the centre of cell (cx, cy) of
// the 10 x 10 grid above.
Evaluations at_cells(const std::vector<double>& fitness, const std::vector<std::pair<int, int>>& cells) {
  const int n = static_cast<int>(fitness.size());
  Evaluations e;
  e.fitness = Eigen::Map<const Eigen::VectorXd>(fitness.data(), n);
  e.descriptors.resize(2, n);
  for (int i = 0; i < n; ++i) {
    e.descriptors(0, i) = -10.24 + 2.048 * (cells[i].first + 0.5);
    e.descriptors(1, i) = -10.24 + 2.048 * (cells[i].second + 0.5);
  }
  e.valid.assign(n, 1);
  return e;
}

// One elite in cell (cx, cy) with fitness f.
void put_elite(Archive& archive, int cx, int cy, double f) {
  EvaluatedBatch b;
  b.genotypes = Eigen::MatrixXf::Constant(archive.genotype_dim(), 1, 0.25f);
  const Evaluations e = at_cells({f}, {{cx, cy}});
  b.fitness = e.fitness;
  b.descriptors = e.descriptors;
  b.valid = e.valid;
  archive.add(b);
}

// The mean CMA-ES moves to when told `best_first` in its first generation: the weighted
// recombination of the best half (c_m = 1).
Eigen::VectorXd recombined(const CmaEs& cma, const Eigen::MatrixXf& samples, const std::vector<int>& best_first) {
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(samples.rows());
  for (int r = 0; r < cma.parents(); ++r) mean += cma.weights()[r] * samples.col(best_first[r]).cast<double>();
  return mean;
}

TEST(CmaMeRanking, ValidFirstThenStageThenValueTiesByIndex) {
  const std::vector<int> candidates = {0, 1, 2, 3, 4, 5};
  const std::vector<uint8_t> valid = {1, 0, 1, 1, 1, 1};
  const std::vector<int> stage = {0, 2, 1, 2, 0, 2};
  const std::vector<double> value = {5, 9, 1, -3, 5, 4};
  EXPECT_EQ(rank_by_stage_then_value(candidates, valid, stage, value), (std::vector<int>{5, 3, 2, 0, 4, 1}));
}

TEST(CmaMeRanking, AnnealedThresholdsFollowTheBatchRule) {
  EXPECT_DOUBLE_EQ(annealed_threshold(10, 1, 20, 0.1), 0.9 * 10 + 0.1 * 20);
  EXPECT_DOUBLE_EQ(annealed_threshold(10, 2, 20, 0.5), 0.25 * 10 + 0.75 * 20);
  EXPECT_DOUBLE_EQ(annealed_threshold(10, 3, 20, 0), 10);  // alpha 0: CMA-ES
  EXPECT_DOUBLE_EQ(annealed_threshold(10, 3, 20, 1), 20);  // alpha 1: the mean of the new values
}

TEST(CmaMe, TheImprovementRankingPutsNewCellsFirstThenImprovementsThenTheRest) {
  Experiment e = sphere("pool_size: 1 batch_size: 4");
  auto& cma = dynamic_cast<CmaMeEmitter&>(*e.emitter);
  put_elite(*e.archive, 5, 5, 50);
  const CandidateBatch c = cma.ask(0, *e.archive);
  ASSERT_EQ(c.size(), 4);
  const Eigen::MatrixXf x = c.genotypes();
  // 0 improves the elite by 10; 1 and 2 find new cells (2 the fitter); 3 falls 20 below.
  cma.tell(0, c, at_cells({60, 20, 30, 30}, {{5, 5}, {1, 1}, {2, 2}, {5, 5}}), *e.archive);
  const Eigen::VectorXd expected = recombined(cma.member(0), x, {2, 1, 0, 3});
  EXPECT_TRUE(cma.member(0).mean().isApprox(expected, 1e-6)) << cma.member(0).mean().transpose();
  EXPECT_EQ(cma.restarts(), 0u);
  EXPECT_EQ(e.archive->filled(), 3);
}

TEST(CmaMe, CmaMaeRanksByFitnessAboveTheThresholdAndAnnealsIt) {
  Experiment e = sphere("pool_size: 1 batch_size: 4 archive_learning_rate: 0.5 min_threshold: 0");
  auto& cma = dynamic_cast<CmaMeEmitter&>(*e.emitter);
  CandidateBatch c = cma.ask(0, *e.archive);
  Eigen::MatrixXf x = c.genotypes();
  // Every threshold starts at 0: the ranking is by fitness.
  cma.tell(0, c, at_cells({10, 20, 5, -1}, {{3, 3}, {3, 3}, {4, 4}, {6, 6}}), *e.archive);
  EXPECT_TRUE(cma.member(0).mean().isApprox(recombined(cma.member(0), x, {1, 0, 2, 3}), 1e-6));
  const int c33 = 3 + 10 * 3, c44 = 4 + 10 * 4, c66 = 6 + 10 * 6;
  ASSERT_EQ(cma.thresholds().size(), 100u);
  EXPECT_DOUBLE_EQ(cma.thresholds()[c33], 0.75 * 15);  // two passed: (1 - 0.25) * mean(10, 20)
  EXPECT_DOUBLE_EQ(cma.thresholds()[c44], 0.5 * 5);
  EXPECT_DOUBLE_EQ(cma.thresholds()[c66], 0);  // -1 did not pass 0
  EXPECT_EQ(e.archive->filled(), 3) << "the result archive takes every cell's best, -1 included";
  // Against thresholds 11.25 and 2.5, 4 in cell (4,4) (value 1.5) beats 12 in cell (3,3) (0.75).
  c = cma.ask(1, *e.archive);
  x = c.genotypes();
  const Eigen::VectorXd before = cma.member(0).mean();
  cma.tell(1, c, at_cells({12, 4, 0, 1}, {{3, 3}, {4, 4}, {7, 7}, {8, 8}}), *e.archive);
  const CmaEs& m = cma.member(0);
  // Second generation: mean + sum w (x - mean) is the recombination again.
  EXPECT_TRUE(m.mean().isApprox(recombined(m, x, {1, 3, 0, 2}), 1e-6)) << (m.mean() - before).transpose();
  EXPECT_DOUBLE_EQ(cma.thresholds()[c33], 0.5 * 11.25 + 0.5 * 12);
}

TEST(CmaMe, TheRandomDirectionRankingPutsWhatEnteredFirst) {
  Experiment e = sphere("pool_size: 1 batch_size: 4 ranking: RANDOM_DIRECTION");
  auto& cma = dynamic_cast<CmaMeEmitter&>(*e.emitter);
  put_elite(*e.archive, 5, 5, 50);
  const CandidateBatch c = cma.ask(0, *e.archive);
  const Eigen::MatrixXf x = c.genotypes();
  // Only 1 and 3 enter (a new cell, an improvement); 0 and 2 fall below the elite.
  cma.tell(0, c, at_cells({10, 20, 10, 60}, {{5, 5}, {1, 1}, {5, 5}, {5, 5}}), *e.archive);
  const Eigen::VectorXd a = recombined(cma.member(0), x, {1, 3, 0, 2}), b = recombined(cma.member(0), x, {3, 1, 0, 2});
  EXPECT_TRUE(cma.member(0).mean().isApprox(a, 1e-6) || cma.member(0).mean().isApprox(b, 1e-6));
}

TEST(CmaMe, AnEmitterWhoseCandidatesAllFailToEnterRestartsFromAnElite) {
  for (const char* rule : {"", "restart_rule: BASIC"}) {
    Experiment e = sphere(std::string("pool_size: 2 batch_size: 4 ") + rule);
    auto& cma = dynamic_cast<CmaMeEmitter&>(*e.emitter);
    put_elite(*e.archive, 5, 5, 50);
    const CandidateBatch c = cma.ask(0, *e.archive);
    ASSERT_EQ(c.size(), 8);
    // Emitter 0's four fall below the elite; emitter 1's first finds a new cell.
    cma.tell(0, c, at_cells({1, 2, 3, 4, 5, 6, 7, 8}, {{5, 5}, {5, 5}, {5, 5}, {5, 5}, {0, 0}, {5, 5}, {5, 5}, {5, 5}}),
             *e.archive);
    if (*rule == '\0') {
      EXPECT_EQ(cma.restarts(), 1u);
      EXPECT_EQ(cma.member(0).restarts(), 1);
      EXPECT_EQ(cma.member(0).generation(), 0u);
      EXPECT_EQ(cma.member_evaluations(0), 0u);
      EXPECT_EQ(cma.member(1).generation(), 1u);
      EXPECT_EQ(cma.member_evaluations(1), 4u);
      // The restart mean is an elite's genotype, at the initial step size.
      bool at_elite = false;
      for (int cell : e.archive->filled_cells())
        at_elite |= cma.member(0).mean().cast<float>() == e.archive->genotypes().col(cell);
      EXPECT_TRUE(at_elite);
      EXPECT_EQ(cma.member(0).sigma(), 0.5);
    } else {
      EXPECT_EQ(cma.restarts(), 0u) << "the basic rule restarts only on CMA-ES's conditions";
    }
  }
}

TEST(CmaMe, EmittersTakeTurnsByTheirEvaluationsSinceTheirLastRestart) {
  Experiment e = sphere("pool_size: 3 batch_size: 4 emitters_per_generation: 1");
  auto& cma = dynamic_cast<CmaMeEmitter&>(*e.emitter);
  std::vector<int> order;
  for (uint64_t g = 0; g < 6; ++g) {
    const CandidateBatch c = cma.ask(g, *e.archive);
    ASSERT_EQ(c.size(), 4);
    std::vector<uint64_t> before(3);
    for (int m = 0; m < 3; ++m) before[m] = cma.member(m).generation();
    // A new cell each time, so nobody restarts.
    cma.tell(g, c, at_cells({1, 2, 3, 4}, {{int(g), 0}, {int(g), 1}, {int(g), 2}, {int(g), 3}}), *e.archive);
    for (int m = 0; m < 3; ++m)
      if (cma.member(m).generation() != before[m]) order.push_back(m);
  }
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 0, 1, 2}));
  EXPECT_EQ(cma.restarts(), 0u);
}

TEST(CmaMe, BadSettingsAreConfigErrorsNamingTheField) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"sigma: 0", "emitter.cma_me.sigma"},
      {"sigma: -1", "emitter.cma_me.sigma"},
      {"pool_size: 0", "emitter.cma_me.pool_size"},
      {"batch_size: 1", "emitter.cma_me.batch_size"},
      {"pool_size: 2 emitters_per_generation: 3", "emitter.cma_me.emitters_per_generation"},
      {"archive_learning_rate: 1.5", "emitter.cma_me.archive_learning_rate"},
      {"archive_learning_rate: 0.01", "emitter.cma_me.min_threshold"},
  };
  for (const auto& [settings, field] : bad) {
    try {
      sphere(settings);
      ADD_FAILURE() << settings << " accepted";
    } catch (const ConfigError& error) {
      EXPECT_NE(std::string(error.what()).find(field), std::string::npos) << error.what();
    }
  }
}

TEST(CmaMe, AFullCovarianceTooLargeForTheMachineIsRefusedWithTheSeparableAdvice) {
  const config::ExperimentConfig c = parse_config_text(
      "name: \"big\" task { name: \"sphere\" function { dimensions: 200000 } } archive { grid { shape: [10, 10] } } "
      "emitter { cma_me { } } budget { max_evaluations: 1000 }",
      "test");
  const MemoryEstimate estimate = estimate_memory(c, make_task_spec(c.task()));
  try {
    check_memory(estimate, 64ull << 30);  // 15 x 2 x 200000^2 doubles: 9.6 TB
    FAIL() << "accepted";
  } catch (const ConfigError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("a full covariance of 200000 genes takes 640.0 GB per emitter"), std::string::npos) << what;
    EXPECT_NE(what.find("separable: true"), std::string::npos) << what;
  }
  config::ExperimentConfig separable = c;
  separable.mutable_emitter()->mutable_cma_me()->set_separable(true);
  EXPECT_NO_THROW(check_memory(estimate_memory(separable, make_task_spec(c.task())), 64ull << 30));
}

TEST(CmaMe, CovariancesTooLargeForACheckpointAreRefusedWithTheSeparableAdvice) {
  // 15 x 2 x 3000^2 doubles: 2.2 GB of state fits 64 GiB, but not a checkpoint's 2 GiB.
  const config::ExperimentConfig c = parse_config_text(
      "name: \"big\" task { name: \"sphere\" function { dimensions: 3000 } } archive { grid { shape: [10, 10] } } "
      "emitter { cma_me { } } budget { max_evaluations: 1000 } output { checkpoint_every: 10 }",
      "test");
  try {
    check_memory(estimate_memory(c, make_task_spec(c.task())), 64ull << 30);
    FAIL() << "accepted";
  } catch (const ConfigError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("a checkpoint can hold"), std::string::npos) << what;
    EXPECT_NE(what.find("separable: true"), std::string::npos) << what;
    EXPECT_EQ(what.find("replay_buffer_size"), std::string::npos) << what;
  }
}

// QDax's CMA-ME test on the sphere (cmame_test.py: 20 genes, 50 x 50 grid, pool 3 of 36,
// sigma 0.5, 2,000 generations), with the bars it sets: coverage above 25 %, the best
// fitness above 95 and a QD score above 50,000 (fitness normalised to [0, 100], as here).
TEST(CmaMe, FillsTheSphereArchiveAsQdaxsTestRequires) {
  Experiment e = sphere("pool_size: 3 batch_size: 36 emitters_per_generation: 1", 20, 50, 2000 * 36);
  run_local(e, 2000);
  const Metrics m = compute_metrics(*e.archive, e.spec.qd_offset);
  EXPECT_GT(m.coverage, 25);
  EXPECT_GT(m.max_fitness, 95);
  EXPECT_GT(m.qd_score, 50000);
}

TEST(CmaMe, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("cma_me", kCmaMe);
  expect_resumes_exactly("cma_me", kCmaMae);
}

}  // namespace
}  // namespace qdfleet
