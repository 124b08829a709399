// ES, NS-ES, NSR-ES and NSRA-ES: climbing, the meta-population, NSRA weights.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <vector>

#include "master/emitters/es_family.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(EsFamily, PlainEsClimbsTheArmFitness) {
  Experiment e = make("es { es { population: 40 sigma: 0.05 learning_rate: 0.05 } }", 20, 41 * 60);
  auto& es = dynamic_cast<EsFamilyEmitter&>(*e.emitter);
  ASSERT_EQ(es.members().size(), 1u);
  run_local(e, 1);
  const double first = es.members()[0].fitness;
  run_local(e, 1000);
  EXPECT_GT(es.members()[0].fitness, first + 0.05);  // -std(x) rises towards 0
}

TEST(EsFamily, NoveltyVariantsKeepFiveMembersAndEvaluateOnlyMovedMeans) {
  Experiment e = make(kNsEs);
  auto& es = dynamic_cast<EsFamilyEmitter&>(*e.emitter);
  ASSERT_EQ(es.members().size(), 5u);
  EXPECT_EQ(e.emitter->ask(0, *e.archive).size(), 5 + 20);  // all five means, then samples
  EXPECT_EQ(e.emitter->counted_evaluations(e.emitter->ask(0, *e.archive)), 20);  // as the paper
  run_local(e, 1);
  EXPECT_EQ(e.emitter->ask(1, *e.archive).size(), 1 + 20);  // only the member that moved
}

// NS-ES (Conti et al.) picks the member to step with probability proportional to its
// novelty: here the novelty of each member's descriptor against the archive's elites,
// computed in the test from its definition, against the choices of 20,000 generations.
TEST(EsFamily, NsEsPicksMembersInProportionToTheirNovelty) {
  Experiment e = make("es { objective: NOVELTY es { population: 20 } novelty { k: 3 source: ELITES } }");
  auto& es = dynamic_cast<EsFamilyEmitter&>(*e.emitter);
  run_local(e, 8);
  const int m = static_cast<int>(es.members().size());
  ASSERT_EQ(m, 5);
  std::vector<double> novelty(m);
  const std::vector<int> filled = e.archive->filled_cells();
  for (int i = 0; i < m; ++i) {
    ASSERT_TRUE(es.members()[i].valid);
    std::vector<double> d;
    for (int c : filled) d.push_back((e.archive->descriptors().col(c) - es.members()[i].descriptor).norm());
    std::sort(d.begin(), d.end());
    novelty[i] = (d[0] + d[1] + d[2]) / 3;
  }
  const double total = std::accumulate(novelty.begin(), novelty.end(), 0.0);
  std::vector<int> chosen(m, 0);
  const int draws = 20000;
  for (int g = 0; g < draws; ++g) {
    e.emitter->ask(e.generation + static_cast<uint64_t>(g), *e.archive);
    ++chosen[es.chosen()];
  }
  for (int i = 0; i < m; ++i) {
    const double p = novelty[i] / total;
    // Binomial standard deviation over 20,000 draws: at most 0.0036; 4.5 of them.
    EXPECT_NEAR(static_cast<double>(chosen[i]) / draws, p, 0.016) << "member " << i;
  }
}

// The MEMES reference's schedule, step by step (stagnation period 3 here).
TEST(EsFamily, NsraWeightFollowsTheReferenceSchedule) {
  Experiment e = make(kNsraEs);
  auto& es = dynamic_cast<EsFamilyEmitter&>(*e.emitter);
  EXPECT_DOUBLE_EQ(es.fitness_weight(), 1.0);
  auto tell_means = [&](uint64_t t, double mean_fitness) {
    const CandidateBatch c = es.ask(t, *e.archive);
    Evaluations r = evaluate(e, c, t);
    const int means = c.size() - 20;
    for (int j = 0; j < means; ++j) r.fitness[j] = mean_fitness - 0.001 * j;
    es.tell(t, c, r, *e.archive);
  };
  tell_means(0, -0.4);  // five means: the lowest, -0.404, is the first best; w unchanged
  EXPECT_DOUBLE_EQ(es.fitness_weight(), 1.0);
  for (uint64_t t = 1; t <= 3; ++t) tell_means(t, -0.45);  // three stagnating generations
  EXPECT_EQ(es.stagnation(), 3);
  EXPECT_FALSE(es.decreasing());
  EXPECT_DOUBLE_EQ(es.fitness_weight(), 1.0);  // rising, capped at 1
  tell_means(4, -0.45);  // more than 3: decrease mode
  EXPECT_TRUE(es.decreasing());
  EXPECT_NEAR(es.fitness_weight(), 0.95, 1e-12);
  tell_means(5, -0.45);  // still below the best: down again
  EXPECT_NEAR(es.fitness_weight(), 0.90, 1e-12);
  tell_means(6, -0.1);   // the best is beaten: rising again
  EXPECT_FALSE(es.decreasing());
  EXPECT_NEAR(es.fitness_weight(), 0.95, 1e-12);
  tell_means(7, -0.2);   // not better than -0.1, but not in decrease mode: still rising
  EXPECT_NEAR(es.fitness_weight(), 1.0, 1e-12);
  EXPECT_EQ(es.stagnation(), 1);
}

TEST(EsFamily, NsrObjectiveRanksTheWeightedRawValuesUnlessAskedToWeightRanks) {
  // Ranking w * fitness + (1 - w) * novelty and weighting the two ranks are different
  // objectives: from the same start they must move the means differently.
  Experiment raw = make("es { objective: NOVELTY_FITNESS es { population: 20 } }");
  Experiment ranks = make("es { objective: NOVELTY_FITNESS es { population: 20 } weight_ranks: true }");
  run_local(raw, 4);
  run_local(ranks, 4);
  const auto& a = dynamic_cast<EsFamilyEmitter&>(*raw.emitter);
  const auto& b = dynamic_cast<EsFamilyEmitter&>(*ranks.emitter);
  bool differ = false;
  for (size_t m = 0; m < a.members().size(); ++m)
    differ |= !(a.members()[m].es.mean().array() == b.members()[m].es.mean().array()).all();
  EXPECT_TRUE(differ);
}

TEST(EsFamily, BadSettingsAreRejectedWithTheirName) {
  EXPECT_NE(config_error_of("es { novelty { k: 0 } }").find("emitter.es.novelty.k"), std::string::npos);
  EXPECT_NE(config_error_of("es { fitness_weight: 2 }").find("emitter.es.fitness_weight"), std::string::npos);
  EXPECT_NE(config_error_of("es { stagnation_generations: 0 }").find("emitter.es.stagnation_generations"),
            std::string::npos);
  EXPECT_NE(config_error_of("es { es { learning_rate: -1 } }").find("emitter.es.es.learning_rate"),
            std::string::npos);
}

TEST(EsFamily, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("es", kEs);
  expect_resumes_exactly("es", kNsEs);
  expect_resumes_exactly("es", kNsrEs);
  expect_resumes_exactly("es", kNsraEs);
}

}  // namespace
}  // namespace qdfleet
