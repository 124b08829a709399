// Gaussian mutation, polynomial mutation and SBX: their formulas (Deb 2001, as Sferes2
// applies them) recomputed here from the same draws, their statistics and their bounds.
#include <gtest/gtest.h>

#include <cmath>

#include "common/rng.h"
#include "master/emitters/mutation.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

const Eigen::VectorXf kLo = Eigen::VectorXf::Zero(3), kHi = Eigen::VectorXf::Ones(3);

TEST(GaussianMutation, AddsSigmaTimesStandardNormalsAndClips) {
  const Eigen::MatrixXf parents = Eigen::MatrixXf::Constant(3, 20000, 0.5f);
  Rng rng(7);
  const Eigen::MatrixXf c = gaussian_mutation(parents, 0.05f, kLo, kHi, rng);
  const double mean = (c.array() - 0.5f).mean();
  const double sd = std::sqrt((c.array() - 0.5f).square().mean());
  EXPECT_NEAR(mean, 0.0, 0.002);
  EXPECT_NEAR(sd, 0.05, 0.002);
  Rng big(7);
  const Eigen::MatrixXf clipped = gaussian_mutation(parents, 10.0f, kLo, kHi, big);
  EXPECT_GE(clipped.minCoeff(), 0.0f);
  EXPECT_LE(clipped.maxCoeff(), 1.0f);
}

TEST(PolynomialMutation, MovesEachGeneWithProbabilityRateByDebsDelta) {
  Eigen::MatrixXf x = Eigen::MatrixXf::Constant(3, 2, 0.5f);
  const double eta = 10, rate = 0.5;
  Rng rng(11), replay(11);
  polynomial_mutation(x, eta, rate, 0.0, 2.0, 2 * kLo.array() - 1, 2 * kHi, rng);
  for (int j = 0; j < 2; ++j)
    for (int k = 0; k < 3; ++k) {
      double want = 0.5;
      if (replay.uniform() < rate) {
        const double r = replay.uniform();
        const double delta = r < 0.5 ? std::pow(2 * r, 1 / (eta + 1)) - 1 : 1 - std::pow(2 * (1 - r), 1 / (eta + 1));
        want += delta * 2.0;  // scaled to the range's width
      }
      EXPECT_FLOAT_EQ(x(k, j), static_cast<float>(want)) << k << "," << j;
    }
  // Rate 0 moves nothing; rate 1 moves every gene, and a large eta moves it little.
  Eigen::MatrixXf y = Eigen::MatrixXf::Constant(3, 1000, 0.5f);
  polynomial_mutation(y, 10, 0.0, 0, 1, kLo, kHi, rng);
  EXPECT_TRUE((y.array() == 0.5f).all());
  polynomial_mutation(y, 100, 1.0, 0, 1, kLo, kHi, rng);
  EXPECT_TRUE((y.array() != 0.5f).all());
  EXPECT_LT((y.array() - 0.5f).abs().maxCoeff(), 0.1f);
}

TEST(SbxCrossover, CrossesWithinTheRangeCopiesOtherwiseAndGivesTwoChildrenAPair) {
  Eigen::MatrixXf p1(3, 500), p2(3, 500);
  Rng init(3);
  for (int j = 0; j < 500; ++j)
    for (int k = 0; k < 3; ++k) {
      p1(k, j) = static_cast<float>(init.uniform());
      p2(k, j) = static_cast<float>(init.uniform());
    }
  Rng rng(5);
  const Eigen::MatrixXf c = sbx_crossover(p1, p2, 10, 0.0, 0, 1, kLo, kHi, rng);
  ASSERT_EQ(c.cols(), 1000);
  for (int j = 0; j < 500; ++j) {
    // No crossing: the two parents, in either order.
    const bool same = (c.col(2 * j) == p1.col(j) && c.col(2 * j + 1) == p2.col(j)) ||
                      (c.col(2 * j) == p2.col(j) && c.col(2 * j + 1) == p1.col(j));
    EXPECT_TRUE(same) << j;
  }
  const Eigen::MatrixXf x = sbx_crossover(p1, p2, 10, 1.0, 0, 1, kLo, kHi, rng);
  EXPECT_GE(x.minCoeff(), 0.0f);
  EXPECT_LE(x.maxCoeff(), 1.0f);
  // Crossed children stay near their parents' span: on average their midpoint is the
  // parents' midpoint, and identical parents give themselves back.
  double drift = 0;
  for (int j = 0; j < 500; ++j)
    drift += ((x.col(2 * j) + x.col(2 * j + 1)) - (p1.col(j) + p2.col(j))).sum();
  EXPECT_NEAR(drift / (500 * 3), 0.0, 0.02);
  const Eigen::MatrixXf twins = sbx_crossover(p1, p1, 10, 1.0, 0, 1, kLo, kHi, rng);
  for (int j = 0; j < 500; ++j) EXPECT_EQ(twins.col(2 * j), p1.col(j));
}

TEST(MapElitesOperators, EveryOperatorFillsTheArmArchiveAndKeepsTheBatchSize) {
  for (const char* variation : {"isoline { }", "gaussian { sigma: 0.05 }", "polynomial { }", "sbx { }"}) {
    Experiment e = make(std::string("map_elites { batch_size: 33 ") + variation + " }", 10, 33 * 20);
    run_local(e, 1);
    EXPECT_EQ(e.emitter->ask(1, *e.archive).size(), 33) << variation;
    run_local(e, 100);
    EXPECT_EQ(e.evaluations, 33u * 20) << variation;
    EXPECT_GT(e.archive->filled(), 25) << variation;
    const Eigen::MatrixXf g = e.emitter->ask(21, *e.archive).genotypes();
    EXPECT_GE(g.minCoeff(), 0.0f) << variation;  // the arm's bounds
    EXPECT_LE(g.maxCoeff(), 1.0f) << variation;
  }
}

TEST(MapElitesOperators, PolynomialAndSbxNeedAFiniteRange) {
  auto error_of = [](const std::string& variation) {
    auto cfg = parse_config_text(config_text("map_elites { " + variation + " }"), "test");
    cfg.mutable_task()->Clear();
    cfg.mutable_task()->set_name("ant_omni");  // 2-D descriptors, as the test grid
    try {
      Experiment::create(cfg);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("polynomial { }").find("emitter.map_elites.polynomial.range"), std::string::npos);
  EXPECT_NE(error_of("sbx { }").find("emitter.map_elites.sbx.range"), std::string::npos);
  EXPECT_EQ(error_of("sbx { range { min: -1 max: 1 } }"), "");
  EXPECT_NE(config_error_of("map_elites { polynomial { rate: 2 } }").find("polynomial.rate"), std::string::npos);
  EXPECT_NE(config_error_of("map_elites { gaussian { sigma: 0 } }").find("gaussian.sigma"), std::string::npos);
}

}  // namespace
}  // namespace qdfleet
