// MEMES and MEMES-all: stale counters and restarts, offers, explorers and the FIFO.
#include <gtest/gtest.h>

#include "master/archive/metrics.h"
#include "master/emitters/memes.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(Memes, StaleCounterResetsOnInsertionAndRestartsFromAnEliteAboveTheLimit) {
  Experiment e = make("memes { emitters: 2 es { population: 4 } max_stale: 2 explore_proportion: 0 }");
  auto& memes = dynamic_cast<MemesEmitter&>(*e.emitter);
  const int g = 5;  // mean + 4 samples per emitter
  auto evals = [&](bool means_valid, double x) {
    Evaluations r;
    r.fitness = Eigen::VectorXd::LinSpaced(2 * g, -1, 0);
    r.descriptors = Eigen::MatrixXd::Constant(2, 2 * g, x);
    r.valid.assign(2 * g, 1);
    r.valid[0] = r.valid[g] = means_valid;
    return r;
  };
  CandidateBatch c = memes.ask(0, *e.archive);
  ASSERT_EQ(c.size(), 2 * g);
  memes.tell(0, c, evals(true, 0.3), *e.archive);
  // Both means landed in the same (empty) cell: one entered. The other did not.
  EXPECT_EQ(e.archive->filled(), 1);
  EXPECT_EQ(memes.members()[0].stale + memes.members()[1].stale, 1);
  // Invalid offers never enter: the counters grow, and above 2 the emitter restarts from an
  // elite (the only one) with a fresh optimiser.
  const Eigen::VectorXf elite = e.archive->genotypes().col(e.archive->selection_order()[0]);
  for (uint64_t t = 1; t <= 3; ++t) memes.tell(t, memes.ask(t, *e.archive), evals(false, 0.3), *e.archive);
  EXPECT_GE(memes.restarts(), 1u);
  bool restarted_at_elite = false;
  for (const EsMember& m : memes.members())
    restarted_at_elite |= m.es.steps() == 0 && (m.es.mean().array() == elite.array()).all();
  EXPECT_TRUE(restarted_at_elite);
  for (const EsMember& m : memes.members()) EXPECT_LE(m.stale, 2);
  // A valid offer into an empty cell resets the counter.
  memes.tell(4, memes.ask(4, *e.archive), evals(true, 0.9), *e.archive);
  EXPECT_TRUE(memes.members()[0].stale == 0 || memes.members()[1].stale == 0);
}

TEST(Memes, OffersOnlyMeansUnlessMemesAll) {
  Experiment plain = make(kMemes), all = make(kMemesAll);
  for (Experiment* e : {&plain, &all}) {
    const CandidateBatch c = e->emitter->ask(0, *e->archive);
    ASSERT_EQ(c.size(), 4 * 17);
    const InsertStats s = e->emitter->tell(0, c, evaluate(*e, c, 0), *e->archive);
    EXPECT_EQ(s.offered, e == &plain ? 4 : 4 * 17);
  }
  EXPECT_GT(all.archive->filled(), plain.archive->filled());
}

TEST(Memes, ExplorersFollowNoveltyAndTheFifoHoldsTheOffers) {
  Experiment e = make("memes { emitters: 4 es { population: 16 } novelty { fifo_size: 6 } }");
  auto& memes = dynamic_cast<MemesEmitter&>(*e.emitter);
  EXPECT_TRUE(memes.members()[0].explore && memes.members()[1].explore);
  EXPECT_FALSE(memes.members()[2].explore || memes.members()[3].explore);
  run_local(e, 1);
  EXPECT_EQ(memes.novelty().archive().size(), 4);
  run_local(e, 1);
  EXPECT_EQ(memes.novelty().archive().size(), 6);  // FIFO of 6: the oldest two replaced
}

TEST(Memes, ImprovesTheArchiveOnTheArm) {
  Experiment e = make("memes { emitters: 8 es { population: 32 sigma: 0.05 learning_rate: 0.05 } }", 20, 40000);
  run_local(e, 3);
  const Metrics early = compute_metrics(*e.archive, e.spec.qd_offset);
  run_local(e, 1000);
  const Metrics late = compute_metrics(*e.archive, e.spec.qd_offset);
  EXPECT_GT(late.qd_score, 1.5 * early.qd_score);
  EXPECT_GT(late.max_fitness, early.max_fitness);
}

TEST(Memes, ARestartedEmitterSpendsItsNextGenerationOnSamplesAroundTheElite) {
  Experiment e = make("memes { emitters: 2 es { population: 4 } max_stale: 0 explore_proportion: 0 }");
  auto& memes = dynamic_cast<MemesEmitter&>(*e.emitter);
  // Both means land in one cell: one enters, the other's counter passes max_stale 0 and it
  // restarts at once, from the elite there.
  Evaluations r;
  r.fitness = Eigen::VectorXd::LinSpaced(10, -1, 0);
  r.descriptors = Eigen::MatrixXd::Constant(2, 10, 0.3);
  r.valid.assign(10, 1);
  memes.tell(0, memes.ask(0, *e.archive), r, *e.archive);
  e.generation = 1;
  ASSERT_EQ(memes.restarts(), 1u);
  const std::vector<MemesEmitter::Group> groups = memes.layout();
  int without_mean = 0;
  for (size_t k = 0; k < groups.size(); ++k) {
    if (groups[k].with_mean) continue;
    ++without_mean;
    const EsMember& m = memes.members()[k];
    EXPECT_TRUE(m.restarted);
    bool elite = false;
    for (int c : e.archive->selection_order())
      elite |= (e.archive->genotypes().col(c).array() == m.es.mean().array()).all();
    EXPECT_TRUE(elite) << "restarted from an elite";
  }
  EXPECT_EQ(without_mean, static_cast<int>(memes.restarts()));
  EXPECT_EQ(e.emitter->ask(1, *e.archive).size(), 2 * 5 - without_mean);
  run_local(e, 1);  // the restarted emitter steps from the elite without re-offering it
  for (const EsMember& m : memes.members()) {
    EXPECT_GT(m.es.steps(), 0u);
    EXPECT_FALSE(m.restarted);
  }
}

TEST(MemesAll, OnlyMeansFeedTheNoveltyArchiveAndTheStaleCounters) {
  Experiment e = make("memes { emitters: 1 es { population: 4 } explore_proportion: 1 offer_samples: true }");
  auto& memes = dynamic_cast<MemesEmitter&>(*e.emitter);
  // Every sample beats the mean in the mean's own cell: the mean never enters the archive,
  // but it enters the archive of gradient offspring, which is what resets the counter.
  auto evals = [&](double mean_fitness) {
    Evaluations r;
    r.fitness = Eigen::VectorXd::Constant(5, 1.0);
    r.fitness[0] = mean_fitness;
    r.descriptors = Eigen::MatrixXd::Constant(2, 5, 0.3);
    r.valid.assign(5, 1);
    return r;
  };
  memes.tell(0, memes.ask(0, *e.archive), evals(0.0), *e.archive);
  EXPECT_EQ(memes.novelty().archive().size(), 1);  // the mean, not the four samples
  EXPECT_EQ(memes.members()[0].stale, 0);
  EXPECT_EQ(e.archive->fitness()[e.archive->selection_order()[0]], 1.0);  // a sample's
  memes.tell(1, memes.ask(1, *e.archive), evals(0.0), *e.archive);
  EXPECT_EQ(memes.members()[0].stale, 1);  // no better than the first mean
  memes.tell(2, memes.ask(2, *e.archive), evals(0.5), *e.archive);
  EXPECT_EQ(memes.members()[0].stale, 0);  // a better mean, though the sample still rules
  EXPECT_EQ(memes.novelty().archive().size(), 3);
}

TEST(Memes, CountsEvaluationsAsThePaper) {
  // MEMES counts its emitters' samples (32 x 512 = 16,384 a generation in the paper), not the
  // means; MEMES-all counts everything it offers.
  Experiment plain = make(kMemes), all = make(kMemesAll);
  EXPECT_EQ(plain.emitter->counted_evaluations(plain.emitter->ask(0, *plain.archive)), 4 * 16);
  EXPECT_EQ(all.emitter->counted_evaluations(all.emitter->ask(0, *all.archive)), 4 * 17);
  CandidateBatch cut = plain.emitter->ask(0, *plain.archive);
  cut.truncate(17 + 5);  // the first group and the second's mean and four samples
  EXPECT_EQ(plain.emitter->counted_evaluations(cut), 16 + 4);
}

TEST(Memes, BadSettingsAreRejectedWithTheirName) {
  EXPECT_NE(config_error_of("memes { es { population: 7 } }").find("emitter.memes.es.population"), std::string::npos);
  EXPECT_NE(config_error_of("memes { es { sigma: 0 } }").find("emitter.memes.es.sigma"), std::string::npos);
  EXPECT_NE(config_error_of("memes { explore_proportion: 1.5 }").find("emitter.memes.explore_proportion"),
            std::string::npos);
  EXPECT_NE(config_error_of("memes { novelty { fifo_size: 0 } }").find("emitter.memes.novelty.fifo_size"),
            std::string::npos);
  EXPECT_NE(config_error_of("memes { emitters: 4096 es { population: 4000 } }").find("emitters * (population + 1)"), std::string::npos);
  EXPECT_EQ(config_error_of("memes { emitters: 4096 es { population: 2 } }"), "");
}

TEST(Memes, NeedsEachGenerationWhole) {
  auto cfg = parse_config_text(config_text(kMemes), "test");
  cfg.mutable_scheduler()->set_mode(config::SchedulerConfig::ASYNCHRONOUS);
  try {
    Experiment::create(cfg);
    FAIL() << "asynchronous MEMES accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("emitter.memes needs each generation whole"), std::string::npos)
        << e.what();
  }
}

TEST(Memes, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("memes", kMemes);
  expect_resumes_exactly("memes", kMemesAll);
}

}  // namespace
}  // namespace qdfleet
