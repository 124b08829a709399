// ME-ES: the explore/exploit alternation and its restarts.
#include <gtest/gtest.h>

#include <algorithm>

#include "master/emitters/me_es.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

// Cells whose score is at least the k-th highest.
std::vector<int> best_cells(const Archive& a, const Eigen::VectorXd& score, int k) {
  std::vector<double> sorted(score.data(), score.data() + score.size());
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  const double threshold = sorted[std::min<size_t>(k, sorted.size()) - 1];
  std::vector<int> out;
  for (int j = 0; j < score.size(); ++j)
    if (score[j] >= threshold) out.push_back(a.selection_order()[j]);
  return out;
}

bool mean_is_one_of(const MeEsEmitter& me, const Archive& a, const std::vector<int>& cells) {
  for (int c : cells)
    if ((a.genotypes().col(c).array() == me.member().es.mean().array()).all()) return true;
  return false;
}

TEST(MeEs, ExploresFirstThenAlternatesAndRestartsFromTheRightElites) {
  Experiment e = make(kMeEs);
  auto& me = dynamic_cast<MeEsEmitter&>(*e.emitter);
  EXPECT_TRUE(me.explores_from(0));
  EXPECT_FALSE(me.explores_from(3));
  EXPECT_TRUE(me.explores_from(6));
  EXPECT_TRUE(me.member().explore);
  EXPECT_EQ(e.emitter->ask(0, *e.archive).size(), 21);  // the mean and 20 samples
  run_local(e, 3);  // explore 0..2; then exploit, restarting after generation 2
  EXPECT_FALSE(me.member().explore);
  EXPECT_EQ(me.member().es.steps(), 0u);  // fresh optimiser
  const Archive& a = *e.archive;
  // Exploit: one of the two fittest elites, or one of the two fittest recent means.
  Eigen::VectorXd fitness(a.filled());
  for (int j = 0; j < a.filled(); ++j) fitness[j] = a.fitness()[a.selection_order()[j]];
  bool from_recent = false;
  std::vector<double> recent;
  for (const auto& r : me.recent()) recent.push_back(r.fitness);
  std::vector<double> sorted = recent;
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  for (const auto& r : me.recent())
    if (r.fitness >= sorted[std::min<size_t>(2, sorted.size()) - 1])
      from_recent |= (r.genotype.array() == me.member().es.mean().array()).all();
  EXPECT_TRUE(mean_is_one_of(me, a, best_cells(a, fitness, 2)) || from_recent);
  EXPECT_LE(me.recent().size(), 5u);
  // The restarted mean is an elite already: generation 3 evaluates its samples only.
  EXPECT_EQ(e.emitter->ask(3, *e.archive).size(), 20);
  run_local(e, 3);  // exploit 3..5, then explore from one of the five most novel elites
  EXPECT_TRUE(me.member().explore);
  Eigen::MatrixXd d(a.descriptor_dim(), a.filled());
  for (int j = 0; j < a.filled(); ++j) d.col(j) = a.descriptors().col(a.selection_order()[j]);
  const Eigen::VectorXd novelty = me.novelty().archive().novelty_brute_force(d, me.novelty().k());
  EXPECT_TRUE(mean_is_one_of(me, a, best_cells(a, novelty, 5)));
}

TEST(MeEs, RandomScheduleDrawsEachPeriodsModeFromTheSeed) {
  Experiment e = make("me_es { es { population: 20 } switch_every: 3 schedule: RANDOM }");
  auto& me = dynamic_cast<MeEsEmitter&>(*e.emitter);
  int explore = 0;
  for (uint64_t p = 0; p < 40; ++p) {
    EXPECT_EQ(me.explores_from(3 * p), me.explores_from(3 * p));
    explore += me.explores_from(3 * p);
  }
  EXPECT_GT(explore, 5);
  EXPECT_LT(explore, 35);
}

TEST(MeEs, CountsItsSamplesAsThePaperAndDefaultsToMemesTable2) {
  Experiment e = make(kMeEs);
  EXPECT_EQ(e.emitter->counted_evaluations(e.emitter->ask(0, *e.archive)), 20);
  Experiment d = make("me_es { }");
  const auto& me = dynamic_cast<MeEsEmitter&>(*d.emitter);
  EXPECT_EQ(me.member().es.population(), 10000);
  EXPECT_FLOAT_EQ(me.member().es.parameters().l2_coefficient, 0.01f);
}

TEST(MeEs, BadSettingsAreRejectedWithTheirName) {
  EXPECT_NE(config_error_of("me_es { switch_every: 0 }").find("emitter.me_es.switch_every"), std::string::npos);
  EXPECT_NE(config_error_of("me_es { es { population: 3 } }").find("emitter.me_es.es.population"),
            std::string::npos);
}

TEST(MeEs, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("me_es", kMeEs);
}

}  // namespace
}  // namespace qdfleet
