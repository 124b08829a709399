// ME-Sampling: repeats of a child share its genotype, and their valid mean enters.
#include <gtest/gtest.h>

#include "master/emitters/me_sampling.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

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
  Eigen::VectorXf genotype(c.genotype_dim());
  avg.genotype_of(0, genotype.data());  // built only when asked for (the archive asks for elites only)
  EXPECT_TRUE((genotype.array() == c.genotype(0).array()).all());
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
    clean->evaluate(x.data(), 1, &seed, &f, d, &v, nullptr);
    err_single += std::abs(r.fitness[ch * 4] - f);
    err_mean += std::abs(avg.fitness[ch] - f);
  }
  EXPECT_LT(err_mean, err_single);
}

TEST(MeSampling, BadSettingsAreRejectedWithTheirName) {
  EXPECT_NE(config_error_of("me_sampling { samples: 0 }").find("emitter.me_sampling.samples"), std::string::npos);
  EXPECT_NE(config_error_of("me_sampling { map_elites { batch_size: 0 } }")
                .find("emitter.me_sampling.map_elites.batch_size"),
            std::string::npos);
}

TEST(MeSampling, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("me_sampling", kMeSampling);
}

}  // namespace
}  // namespace qdfleet
