// Corrected metrics (--reevaluate): medians on hand-made evaluations, and whole
// re-evaluations through the master and an in-process worker on the deterministic and the
// noisy arm.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

#include "common/config_error.h"
#include "master/archive/metrics.h"
#include "master/run/experiment_config.h"
#include "master/run/master.h"
#include "master/run/reevaluation.h"
#include "tests/run/in_process_fleet.h"
#include "worker/worker.h"

namespace qdfleet {
namespace {

TEST(Median, OddEvenAndSingle) {
  std::vector<double> odd{5, 1, 3};
  EXPECT_EQ(median_of(odd), 3);
  std::vector<double> even{4, 1, 3, 2};
  EXPECT_EQ(median_of(even), 2.5);
  std::vector<double> one{-7};
  EXPECT_EQ(median_of(one), -7);
  std::vector<double> same{0.1, 0.1};
  EXPECT_EQ(median_of(same), 0.1);  // exact, not (a + b) / 2 rounded
  std::vector<double> none;
  EXPECT_THROW(median_of(none), std::invalid_argument);
}

// A 2x2 grid over [0, 1]^2 with elites in cells 0 and 3 (and 1 for the dropped one).
struct HandMade {
  std::shared_ptr<const CellLocator> locator = std::make_shared<GridLocator>(
      std::vector<uint32_t>{2, 2}, Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1));
  Archive original{locator, 3};
  HandMade() {
    const double d0[2] = {0.1, 0.1}, d1[2] = {0.9, 0.1}, d3[2] = {0.9, 0.9};
    const float g0[3] = {0, 0, 0}, g1[3] = {1, 1, 1}, g3[3] = {3, 3, 3};
    original.restore_cell(0, 1.0, d0, g0);
    original.restore_cell(1, 2.0, d1, g1);
    original.restore_cell(3, 4.0, d3, g3);
  }
};

Evaluations evaluations(const std::vector<double>& f, const std::vector<std::array<double, 2>>& d,
                        const std::vector<uint8_t>& valid) {
  Evaluations e;
  e.fitness = Eigen::Map<const Eigen::VectorXd>(f.data(), static_cast<Eigen::Index>(f.size()));
  e.descriptors.resize(2, static_cast<Eigen::Index>(d.size()));
  for (size_t i = 0; i < d.size(); ++i) e.descriptors.col(i) << d[i][0], d[i][1];
  e.valid = valid;
  return e;
}

TEST(ReevaluationEmitter, AsksEachEliteAsOneBaseWithRepeatsOfScaleZero) {
  HandMade h;
  ReevaluationEmitter em(h.original, 4, 2);
  EXPECT_EQ(em.elites(), 3);
  EXPECT_EQ(em.generations(), 2u);
  const CandidateBatch b0 = em.ask(0, h.original);
  ASSERT_EQ(b0.bases(), 2);
  ASSERT_EQ(b0.size(), 8);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(b0.base_of(i), i / 4);
    EXPECT_EQ(b0.scale_of(i), 0.0f);
  }
  EXPECT_EQ(b0.genotype(0)[0], 0.0f);  // ascending cells: cell 0, then cell 1
  EXPECT_EQ(b0.genotype(4)[0], 1.0f);
  const CandidateBatch b1 = em.ask(1, h.original);
  ASSERT_EQ(b1.size(), 4);
  EXPECT_EQ(b1.genotype(0)[0], 3.0f);
  EXPECT_EQ(em.ask(2, h.original).size(), 0);
}

TEST(ReevaluationEmitter, MediansOverValidEvaluationsOnly) {
  HandMade h;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  // R = 5, all elites in one generation.
  ReevaluationEmitter em(h.original, 5, 100);
  const CandidateBatch batch = em.ask(0, h.original);
  ASSERT_EQ(batch.size(), 15);
  Archive corrected(h.locator, 3);
  const Evaluations ev = evaluations(
      // cell 0: five valid; odd median per dimension, each from a different evaluation.
      {0.5, 0.9, 0.7, 0.1, 0.3,
       // cell 1: the flag, a NaN fitness and an infinite descriptor invalidate three of five
       //         (each with an extreme value that would move the median); two left: even.
       99, nan, 50, 0.4, 0.2,
       // cell 3: nothing valid; dropped.
       1, 2, 3, 4, 5},
      {{0.1, 0.4}, {0.2, 0.3}, {0.3, 0.2}, {0.4, 0.1}, {0.05, 0.45},
       {0.9, 0.9}, {0.9, 0.9}, {inf, 0.9}, {0.8, 0.1}, {0.6, 0.3},
       {0.9, 0.9}, {0.9, 0.9}, {0.9, 0.9}, {0.9, 0.9}, {0.9, 0.9}},
      {1, 1, 1, 1, 1, 0, 1, 1, 1, 1, 0, 0, 0, 0, 0});
  em.tell(0, batch, ev, corrected);

  const auto& r = em.results();
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].valid_evaluations, 5);
  EXPECT_EQ(r[0].fitness, 0.5);
  EXPECT_EQ(r[0].descriptor[0], 0.2);
  EXPECT_EQ(r[0].descriptor[1], 0.3);
  EXPECT_EQ(r[0].cell, 0);
  EXPECT_EQ(r[1].valid_evaluations, 2);
  EXPECT_DOUBLE_EQ(r[1].fitness, 0.3);
  EXPECT_DOUBLE_EQ(r[1].descriptor[0], 0.7);
  EXPECT_DOUBLE_EQ(r[1].descriptor[1], 0.2);
  EXPECT_EQ(r[1].cell, 1);
  EXPECT_EQ(r[2].valid_evaluations, 0);
  EXPECT_EQ(r[2].cell, -1);
  EXPECT_EQ(em.invalid_evaluations(), 3u + 5u);

  EXPECT_EQ(corrected.filled(), 2);
  EXPECT_EQ(corrected.fitness()[0], 0.5);
  EXPECT_DOUBLE_EQ(corrected.fitness()[1], 0.3);
  EXPECT_FALSE(corrected.is_filled(3));
  EXPECT_EQ(corrected.genotypes()(0, 1), 1.0f);  // the original elite's genotype
  EXPECT_EQ(corrected.descriptors()(0, 0), 0.2);
}

TEST(ReevaluationEmitter, EliteMovedIntoAnOccupiedCellCompetesByFitness) {
  HandMade h;
  // R = 2, one elite per generation: the collision spans two generations.
  ReevaluationEmitter em(h.original, 2, 1);
  Archive corrected(h.locator, 3);
  for (uint64_t g = 0; g < 3; ++g) {
    const CandidateBatch b = em.ask(g, h.original);
    // Every elite's median lands in cell 3; fitness 1, 2, 2 (a tie keeps the first).
    const double f = g == 0 ? 1.0 : 2.0;
    em.tell(g, b, evaluations({f, f}, {{0.8, 0.8}, {0.8, 0.8}}, {1, 1}), corrected);
  }
  EXPECT_EQ(corrected.filled(), 1);
  EXPECT_EQ(corrected.fitness()[3], 2.0);
  EXPECT_EQ(corrected.genotypes()(0, 3), 1.0f);  // elite of cell 1, not the later tie
}

TEST(ArchiveLoss, PercentOfTheOriginalQdScore) {
  Metrics a, b;
  a.qd_score = 200;
  b.qd_score = 150;
  EXPECT_EQ(archive_loss_percent(a, b), 25);
  EXPECT_EQ(archive_loss_percent(a, a), 0);
  a.qd_score = 0;
  EXPECT_TRUE(std::isnan(archive_loss_percent(a, b)));
}

// Runs `e` through the master and a 2-thread in-process worker; the master writes no files.
void run(Experiment& e) { ASSERT_EQ(run_in_process(e, 2, false).exit_code, 0); }

std::string arm_config(const std::string& noise) {
  return R"(
name: "reeval"
seed: 11
task { name: "arm" arm { dof: 8 )" + noise + R"( } }
archive { grid { shape: [16, 16] } }
emitter { map_elites { batch_size: 64 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 3000 }
output { checkpoint_every: 0 }
)";
}

// Runs the config, then re-evaluates its final archive `repeats` times.
Reevaluation run_and_reevaluate(const std::string& text, int repeats, int per_generation) {
  Experiment e = Experiment::create(parse_config_text(text, "test"));
  run(e);
  checkpoint::Checkpoint cp = e.to_checkpoint();
  Experiment original = Experiment::resume(cp, {});
  Reevaluation r = make_reevaluation("test.pb", cp, std::move(original), repeats, per_generation);
  run(r.experiment);
  return r;
}

TEST(Reevaluation, DeterministicArmKeepsTheArchiveExactly) {
  // 64 candidates per generation: several generations, R even (median of equal values).
  const Reevaluation r = run_and_reevaluate(arm_config(""), 4, 64);
  EXPECT_GT(r.experiment.generation, 1u);
  const ReevaluationReport rep = reevaluation_report(r);
  ASSERT_GT(rep.elites, 50);
  EXPECT_EQ(r.experiment.evaluations, static_cast<uint64_t>(rep.elites) * 4);
  EXPECT_EQ(rep.corrected.coverage, rep.original.coverage);
  EXPECT_EQ(rep.corrected.qd_score, rep.original.qd_score);
  EXPECT_EQ(rep.corrected.max_fitness, rep.original.max_fitness);
  EXPECT_EQ(rep.archive_loss_percent, 0);
  EXPECT_EQ(rep.elites_dropped + rep.elites_moved + rep.elites_displaced, 0);
  const Archive& a = *r.original.archive;
  const Archive& c = *r.experiment.archive;
  EXPECT_EQ(a.fitness(), c.fitness());
  for (int cell : a.filled_cells()) {
    ASSERT_TRUE(c.is_filled(cell));
    EXPECT_EQ(a.descriptors().col(cell), c.descriptors().col(cell));
    EXPECT_EQ(a.genotypes().col(cell), c.genotypes().col(cell));
  }
}

const char* kNoise = "genotype_noise: 0.01 fitness_noise: 0.01 descriptor_noise: 0.01";

TEST(Reevaluation, NoisyArmLosesQdScore) {
  const Reevaluation r = run_and_reevaluate(arm_config(kNoise), 8, kReevaluationCandidatesPerGeneration);
  const ReevaluationReport rep = reevaluation_report(r);
  EXPECT_EQ(r.experiment.generation, 1u);
  EXPECT_EQ(rep.invalid_evaluations, 0u);
  EXPECT_GT(rep.archive_loss_percent, 0);
  EXPECT_LT(rep.corrected.qd_score, rep.original.qd_score);
  EXPECT_LT(rep.corrected.max_fitness, rep.original.max_fitness);  // the lucky draws are gone
  EXPECT_GT(rep.elites_moved, 0);
  // The corrected checkpoint: the source's config and counters, the corrected archive.
  const checkpoint::Checkpoint cp = corrected_checkpoint(r);
  EXPECT_EQ(cp.config().seed(), 11u);
  EXPECT_EQ(cp.evaluations(), 3000u);
  const Experiment back = Experiment::resume(cp, {});
  EXPECT_EQ(back.archive->fitness(), r.experiment.archive->fitness());
  EXPECT_EQ(compute_metrics(*back.archive, back.spec.qd_offset).qd_score, rep.corrected.qd_score);
}

TEST(Reevaluation, EpisodeSeedsDifferFromTheOriginalRun) {
  // With R = 1 every elite's corrected fitness is one fresh noisy draw: none may reproduce
  // the draw that made it an elite.
  const Reevaluation r = run_and_reevaluate(arm_config(kNoise), 1, 1024);
  int same = 0;
  for (const CorrectedElite& e : r.emitter->results()) same += e.fitness == e.original_fitness;
  EXPECT_EQ(same, 0);
}

TEST(Reevaluation, RejectsBadRepeatsAndEmptyArchives) {
  Experiment e = Experiment::create(parse_config_text(arm_config(""), "test"));
  const checkpoint::Checkpoint cp = e.to_checkpoint();
  EXPECT_THROW(make_reevaluation("x.pb", cp, Experiment::resume(cp, {}), 0), ConfigError);
  EXPECT_THROW(make_reevaluation("x.pb", cp, Experiment::resume(cp, {}), 8), ConfigError);
}

}  // namespace
}  // namespace qdfleet
