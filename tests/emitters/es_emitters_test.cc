// The ES-based emitters, ME-Sampling and the candidate encoding they travel in: semantics
// pinned by the papers (stale counters, ME-ES alternation, NSRA weights, averaging), exact
// resume, and the same archive whether candidates are scored here or rebuilt by workers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "common/rng.h"
#include "master/archive/metrics.h"
#include "master/emitters/es_family.h"
#include "master/emitters/me_es.h"
#include "master/emitters/me_sampling.h"
#include "master/emitters/memes.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "master/run/master.h"
#include "tests/run/in_process_fleet.h"
#include "worker/evaluators/evaluator.h"
#include "worker/worker.h"

namespace qdfleet {
namespace {

std::string config_text(const std::string& emitter, int dof = 10, uint64_t evals = 4000) {
  return "name: \"t\" seed: 9 task { name: \"arm\" arm { dof: " + std::to_string(dof) +
         " } } archive { grid { shape: [12, 12] } } emitter { " + emitter +
         " } budget { max_evaluations: " + std::to_string(evals) +
         " } output { checkpoint_every: 0 }";
}

Experiment make(const std::string& emitter, int dof = 10, uint64_t evals = 4000) {
  return Experiment::create(parse_config_text(config_text(emitter, dof, evals), "test"));
}

// Scores a batch here, with the seeds the master would give it.
Evaluations evaluate(const Experiment& e, const CandidateBatch& c, uint64_t generation) {
  std::unique_ptr<Evaluator> ev = make_evaluator(e.config.task());
  const int n = c.size();
  const Eigen::MatrixXf g = c.genotypes();
  std::vector<int64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = episode_seed(e.config.seed(), generation, i);
  Evaluations r;
  r.fitness.resize(n);
  r.descriptors.resize(e.spec.descriptor_dim, n);
  r.valid.assign(n, 0);
  ev->evaluate(g.data(), n, seeds.data(), r.fitness.data(), r.descriptors.data(), r.valid.data());
  return r;
}

// What the master does, without the fleet: generations until the budget is spent.
void run_local(Experiment& e, uint64_t generations) {
  for (uint64_t k = 0; k < generations && !e.finished(); ++k) {
    CandidateBatch c = e.emitter->ask(e.generation, *e.archive);
    const uint64_t left = e.remaining_evaluations();
    if (static_cast<uint64_t>(c.size()) > left) c.truncate(static_cast<int>(left));
    e.emitter->tell(e.generation, c, evaluate(e, c, e.generation), *e.archive);
    e.generation += 1;
    e.evaluations += static_cast<uint64_t>(c.size());
  }
}

void expect_same_archive(const checkpoint::Archive& a, const checkpoint::Archive& b) {
  ASSERT_EQ(a.filled_cells_size(), b.filled_cells_size());
  for (int i = 0; i < a.filled_cells_size(); ++i) ASSERT_EQ(a.filled_cells(i), b.filled_cells(i));
  for (int i = 0; i < a.fitness_size(); ++i) ASSERT_EQ(a.fitness(i), b.fitness(i));
  for (int i = 0; i < a.descriptors_size(); ++i) ASSERT_EQ(a.descriptors(i), b.descriptors(i));
  ASSERT_EQ(a.genotypes_size(), b.genotypes_size());
  for (int i = 0; i < a.genotypes_size(); ++i) ASSERT_EQ(a.genotypes(i), b.genotypes(i));
}

const char* kMemes = "memes { emitters: 4 es { population: 16 } max_stale: 3 }";
const char* kMemesAll = "memes { emitters: 4 es { population: 16 } offer_samples: true }";
const char* kEs = "es { es { population: 20 } }";
const char* kNsEs = "es { objective: NOVELTY es { population: 20 } }";
const char* kNsrEs = "es { objective: NOVELTY_FITNESS es { population: 20 } }";
const char* kNsraEs = "es { objective: ADAPTIVE es { population: 20 } stagnation_generations: 3 }";
const char* kMeEs = "me_es { es { population: 20 } switch_every: 3 }";
const char* kMeSampling = "me_sampling { map_elites { batch_size: 16 } samples: 4 }";
const char* kMapElites = "map_elites { batch_size: 32 }";

// --- Candidate encoding -------------------------------------------------------------

TEST(CandidateBatch, SamplesAreRebuiltExactlyAsTheOptimiserDrawsThem) {
  EsParameters p;
  p.population = 6;
  EsOptimizer es(Eigen::VectorXf::LinSpaced(50, -1, 1), p, 77);
  CandidateBatch b(50);
  EXPECT_EQ(append_es_step(b, es, 3, true), 0);
  ASSERT_EQ(b.size(), 7);
  EXPECT_EQ(b.bases(), 1);
  EXPECT_TRUE((b.genotype(0).array() == es.mean().array()).all());
  for (int i = 0; i < 6; ++i) {
    const Eigen::VectorXf x = b.genotype(1 + i);
    EXPECT_TRUE((x.array() == es.sample(3, i).array()).all()) << i;
  }
  // Mirrored: the pair straddles the mean.
  EXPECT_TRUE(((b.genotype(1) + b.genotype(2)) / 2 - es.mean()).cwiseAbs().maxCoeff() < 1e-6f);
}

TEST(CandidateBatch, SliceAndTruncateKeepGenotypes) {
  Eigen::MatrixXf g = Eigen::MatrixXf::Random(4, 9);
  CandidateBatch b = CandidateBatch::from_genotypes(g);
  b.add_candidate(2, 0.5f, 1234);
  const CandidateBatch s = b.slice(2, 8);
  EXPECT_EQ(s.size(), 8);
  EXPECT_EQ(s.bases(), 7);  // bases 2..8; the perturbed candidate reuses base 2
  for (int i = 0; i < 8; ++i) EXPECT_TRUE((s.genotype(i).array() == b.genotype(2 + i).array()).all());
  b.truncate(3);
  EXPECT_EQ(b.size(), 3);
  EXPECT_TRUE((b.genotypes().array() == g.leftCols(3).array()).all());
}

TEST(CandidateBatch, UnitsRespectCountBytesAndShareBases) {
  // Two ES groups of a 1000-gene mean and 100 samples each.
  CandidateBatch b(1000);
  EsParameters p;
  p.population = 100;
  EsOptimizer a(Eigen::VectorXf::Zero(1000), p, 1), c(Eigen::VectorXf::Ones(1000), p, 2);
  append_es_step(b, a, 0, true);
  append_es_step(b, c, 0, true);
  const int overhead = 300;
  // Room for both means: one unit.
  auto spans = split_into_units(b, 1000, 20000, overhead);
  ASSERT_EQ(spans.size(), 1u);
  EXPECT_EQ(spans[0].count, 202);
  // Room for one mean and its samples only: cut at the second group.
  spans = split_into_units(b, 1000, overhead + 4000 + 101 * kUnitBytesPerCandidate + 10, overhead);
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[0].count, 101);
  EXPECT_EQ(spans[1].first, 101);
  // The count limit applies too; spans tile the batch.
  spans = split_into_units(b, 50, 1 << 30, overhead);
  int next = 0;
  for (const auto& s : spans) {
    EXPECT_EQ(s.first, next);
    EXPECT_LE(s.count, 50);
    next += s.count;
  }
  EXPECT_EQ(next, 202);
  // Base indices are int16 on the wire: never more than 32,767 bases in a unit.
  CandidateBatch many = CandidateBatch::from_genotypes(Eigen::MatrixXf::Zero(1, 40000));
  spans = split_into_units(many, 1 << 30, 1 << 30, overhead);
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[0].count, 32767);
}

// --- Through the fleet ----------------------------------------------------------------

TEST(EsOverTheWire, WorkersRebuildEverySampleBitForBit) {
  // Same archive whether the samples are rebuilt by workers or scored here: the worker's
  // noise is the master's, bit for bit.
  for (const char* emitter : {kMemes, kNsraEs, kMeSampling}) {
    Experiment local = make(emitter, 10, 1500);
    Experiment fleet = make(emitter, 10, 1500);
    run_local(local, 1000);
    fleet.config.mutable_scheduler()->set_unit_size(7);
    const checkpoint::Checkpoint cp = run_in_process(fleet, 2).checkpoint;
    expect_same_archive(local.to_checkpoint().archive(), cp.archive());
    EXPECT_EQ(local.emitter->save_state(), cp.emitter_state()) << emitter;
  }
}

TEST(EsOverTheWire, MemesSendsFarFewerBytesThanGenotypes) {
  Experiment e = make("memes { emitters: 4 es { population: 64 } }", 1000, 4 * 65 * 3);
  const RunSummary s = run_in_process(e, 1).summary;
  EXPECT_EQ(s.evaluations, 780u);
  // A genotype alone is 4,000 bytes; a sample is 22 bytes plus its share of the mean.
  EXPECT_LT(s.work_bytes_per_eval, 4000.0 / 10);
  EXPECT_GT(s.work_bytes_per_eval, kUnitBytesPerCandidate);
  EXPECT_GT(s.result_bytes_per_eval, 8 + 16);
}

// --- MEMES ----------------------------------------------------------------------------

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

// --- ES family ------------------------------------------------------------------------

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
  run_local(e, 1);
  EXPECT_EQ(e.emitter->ask(1, *e.archive).size(), 1 + 20);  // only the member that moved
}

TEST(EsFamily, NsraWeightRisesOnImprovementAndFallsAfterStagnation) {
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
  tell_means(0, -0.4);  // the first best: no change
  EXPECT_DOUBLE_EQ(es.fitness_weight(), 1.0);
  // Three generations without improvement: w falls by one step.
  for (uint64_t t = 1; t <= 3; ++t) tell_means(t, -0.45);
  EXPECT_NEAR(es.fitness_weight(), 0.95, 1e-12);
  tell_means(4, -0.45);
  tell_means(5, -0.45);
  EXPECT_EQ(es.stagnation(), 2);
  // An improvement: w rises again and the counter resets.
  tell_means(6, -0.1);
  EXPECT_NEAR(es.fitness_weight(), 1.0, 1e-12);
  EXPECT_EQ(es.stagnation(), 0);
}

// --- ME-ES ----------------------------------------------------------------------------

TEST(MeEs, AlternatesEveryNGenerationsAndRestartsFromTheFittestOrMostNovelElite) {
  Experiment e = make(kMeEs);
  auto& me = dynamic_cast<MeEsEmitter&>(*e.emitter);
  for (uint64_t t = 0; t < 12; ++t) EXPECT_EQ(me.explores(t), (t / 3) % 2 == 1) << t;
  run_local(e, 3);  // exploit 0..2; the switch to explore happens after generation 2
  EXPECT_TRUE(me.member().explore);
  EXPECT_EQ(me.member().es.steps(), 0u);  // fresh optimiser
  // Restarted from an elite of the archive.
  bool from_elite = false;
  for (int c : e.archive->selection_order())
    from_elite |= (e.archive->genotypes().col(c).array() == me.member().es.mean().array()).all();
  EXPECT_TRUE(from_elite);
  run_local(e, 3);  // explore 3..5, then back to exploit from the fittest elite
  EXPECT_FALSE(me.member().explore);
  int best = e.archive->selection_order()[0];
  for (int c : e.archive->selection_order())
    if (e.archive->fitness()[c] > e.archive->fitness()[best]) best = c;
  EXPECT_TRUE((e.archive->genotypes().col(best).array() == me.member().es.mean().array()).all());
}

// --- ME-Sampling ----------------------------------------------------------------------

TEST(MeSampling, EveryChildIsEvaluatedNTimesAndItsMeanEnters) {
  Experiment e = make(kMeSampling);
  const CandidateBatch c = e.emitter->ask(0, *e.archive);
  ASSERT_EQ(c.size(), 16 * 4);
  EXPECT_EQ(c.bases(), 16);  // the repeats share their child's genotype on the wire
  Evaluations r;
  r.fitness = Eigen::VectorXd::Zero(c.size());
  r.descriptors = Eigen::MatrixXd::Zero(2, c.size());
  r.valid.assign(c.size(), 1);
  // Child 0: fitness 1, 2, 3 and an invalid 100; descriptors averaged likewise.
  for (int i = 0; i < 4; ++i) {
    r.fitness[i] = i + 1;
    r.descriptors.col(i) << 0.1 * (i + 1), 0.5;
  }
  r.fitness[3] = 100;
  r.valid[3] = 0;
  // Child 1: nothing valid.
  for (int i = 4; i < 8; ++i) r.valid[i] = 0;
  const EvaluatedBatch avg = MeSamplingEmitter::average(c, r, 4);
  ASSERT_EQ(avg.size(), 16);
  EXPECT_DOUBLE_EQ(avg.fitness[0], 2.0);
  EXPECT_NEAR(avg.descriptors(0, 0), 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(avg.descriptors(1, 0), 0.5);
  EXPECT_EQ(avg.valid[1], 0);
  EXPECT_TRUE((avg.genotypes.col(0).array() == c.genotype(0).array()).all());
}

TEST(MeSampling, AveragingTamesTheNoisyArm) {
  // Insertions of noisy single evaluations overestimate elites; means of 8 much less so.
  auto cfg = parse_config_text(config_text(kMeSampling), "test");
  cfg.mutable_task()->mutable_arm()->set_fitness_noise(0.05);
  Experiment e = Experiment::create(cfg);
  const CandidateBatch c = e.emitter->ask(0, *e.archive);
  const Evaluations r = evaluate(e, c, 0);
  const EvaluatedBatch avg = MeSamplingEmitter::average(c, r, 4);
  std::unique_ptr<Evaluator> clean;
  auto clean_task = cfg.task();
  clean_task.mutable_arm()->set_fitness_noise(0);
  clean = make_evaluator(clean_task);
  double err_single = 0, err_mean = 0;
  for (int ch = 0; ch < 16; ++ch) {
    const Eigen::VectorXf x = c.genotype(ch * 4);
    double f = 0, d[2];
    uint8_t v = 0;
    const int64_t seed = 1;
    clean->evaluate(x.data(), 1, &seed, &f, d, &v);
    err_single += std::abs(r.fitness[ch * 4] - f);
    err_mean += std::abs(avg.fitness[ch] - f);
  }
  EXPECT_LT(err_mean, err_single);
}

// --- Resume ---------------------------------------------------------------------------

TEST(EmitterCheckpoints, EveryEmitterResumesExactly) {
  for (const char* emitter :
       {kMapElites, kEs, kNsEs, kNsrEs, kNsraEs, kMeEs, kMemes, kMemesAll, kMeSampling}) {
    Experiment straight = make(emitter);
    run_local(straight, 8);
    Experiment first = make(emitter);
    run_local(first, 4);
    const std::string bytes = first.to_checkpoint().SerializeAsString();
    checkpoint::Checkpoint cp;
    ASSERT_TRUE(cp.ParseFromString(bytes));
    Experiment resumed = Experiment::resume(cp, config::ExperimentConfig());
    run_local(resumed, 4);
    expect_same_archive(straight.to_checkpoint().archive(), resumed.to_checkpoint().archive());
    EXPECT_EQ(straight.emitter->save_state(), resumed.emitter->save_state()) << emitter;
  }
}

TEST(EmitterConfig, BadSettingsAreRejectedWithTheirName) {
  auto expect_error = [](const std::string& emitter, const std::string& what) {
    try {
      make(emitter);
      ADD_FAILURE() << "accepted " << emitter;
    } catch (const std::exception& ex) {
      EXPECT_NE(std::string(ex.what()).find(what), std::string::npos) << ex.what();
    }
  };
  expect_error("memes { es { population: 7 } }", "emitter.memes.es.population");
  expect_error("memes { es { sigma: 0 } }", "emitter.memes.es.sigma");
  expect_error("memes { explore_proportion: 1.5 }", "explore_proportion");
  expect_error("es { novelty { k: 0 } }", "emitter.es.novelty.k");
  expect_error("me_es { switch_every: 0 }", "switch_every");
  expect_error("me_sampling { samples: 0 }", "samples");
  auto cfg = parse_config_text(config_text(kMemes), "test");
  cfg.mutable_scheduler()->set_mode(config::SchedulerConfig::ASYNCHRONOUS);
  EXPECT_THROW(Experiment::create(cfg), std::exception);
}

}  // namespace
}  // namespace qdfleet
