// ctest: qdfleet_emitters
#include <gtest/gtest.h>

#include <cmath>

#include "common/config_error.h"
#include "common/rng.h"
#include "master/emitters/es_optimizer.h"

namespace qdfleet {
namespace {

TEST(CenteredRanks, MapRanksOntoMinusHalfToHalf) {
  Eigen::VectorXf s(5);
  s << 3.0f, -1.0f, 10.0f, 0.5f, 2.0f;
  const Eigen::VectorXf r = centered_ranks(s);
  Eigen::VectorXf want(5);
  want << 0.25f, -0.5f, 0.5f, -0.25f, 0.0f;
  for (int i = 0; i < 5; ++i) EXPECT_FLOAT_EQ(r[i], want[i]);
}

TEST(CenteredRanks, TiesAreBrokenByIndexAndTheSumIsZero) {
  Eigen::VectorXf s = Eigen::VectorXf::Constant(4, 1.0f);
  const Eigen::VectorXf r = centered_ranks(s);
  EXPECT_LT(r[0], r[1]);
  EXPECT_LT(r[2], r[3]);
  EXPECT_NEAR(r.sum(), 0.0f, 1e-6f);
  EXPECT_EQ(centered_ranks(Eigen::VectorXf::Constant(1, 7.0f))[0], 0.0f);
}

TEST(EsOptimizer, SamplesAreMirroredPairsAroundTheMean) {
  EsParameters p;
  p.population = 6;
  p.sigma = 0.1f;
  EsOptimizer es(Eigen::VectorXf::Constant(8, 0.5f), p, 11);
  const Eigen::MatrixXf x = es.samples(3);
  for (int pair = 0; pair < 3; ++pair) {
    const Eigen::VectorXf plus = x.col(2 * pair) - es.mean();
    const Eigen::VectorXf minus = x.col(2 * pair + 1) - es.mean();
    EXPECT_LT((plus + minus).cwiseAbs().maxCoeff(), 1e-6f);
    // The noise is exactly the project generator's draw for (step, pair).
    Eigen::VectorXf eps(8);
    fill_normal(es.noise_key(3, pair), 0, eps.data(), 8);
    EXPECT_EQ(x.col(2 * pair), es.mean() + p.sigma * eps);
  }
  EXPECT_NE(es.samples(4), x);  // another step, other noise
}

// Two steps worked by hand in double precision from the samples alone: centred ranks,
// g = 1 / (N sigma) sum_i r_i (x_i - mean) / sigma, the L2 term, and Adam with its bias
// corrections. A wrong 1 / (N sigma), a mis-scaled mirror term, a missing bias correction
// or a wrongly weighted L2 term each move the mean elsewhere.
TEST(EsOptimizer, TwoStepsMatchTheFormulaByHand) {
  EsParameters p;
  p.population = 4;
  p.sigma = 0.05f;
  p.learning_rate = 0.01f;
  p.l2_coefficient = 10.0f;
  Eigen::VectorXf start(3);
  start << 0.1f, -0.2f, 0.3f;
  EsOptimizer es(start, p, 77);
  const double b1 = 0.9, b2 = 0.999, eps = 1e-8;
  Eigen::VectorXd mean = start.cast<double>(), m = Eigen::VectorXd::Zero(3), v = Eigen::VectorXd::Zero(3);
  const double target[3] = {1.0, 1.0, -1.0};
  for (uint64_t t = 0; t < 2; ++t) {
    const Eigen::MatrixXf x = es.samples(t);
    Eigen::VectorXf f(4);
    for (int i = 0; i < 4; ++i) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += (x(k, i) - target[k]) * (x(k, i) - target[k]);
      f[i] = static_cast<float>(-d);
    }
    // Ranks by hand: the best sample gets +0.5, the worst -0.5, evenly spaced between.
    double r[4];
    for (int i = 0; i < 4; ++i) {
      int below = 0;
      for (int j = 0; j < 4; ++j) below += f[j] < f[i];
      r[i] = below / 3.0 - 0.5;
    }
    Eigen::VectorXd g = Eigen::VectorXd::Zero(3);
    for (int i = 0; i < 4; ++i) g += r[i] * (x.col(i).cast<double>() - mean) / p.sigma;
    g /= 4 * p.sigma;
    const Eigen::VectorXd loss = -g + p.l2_coefficient * mean;
    m = b1 * m + (1 - b1) * loss;
    v = b2 * v + (1 - b2) * loss.cwiseProduct(loss);
    const double n = static_cast<double>(t + 1);
    const Eigen::VectorXd m_hat = m / (1 - std::pow(b1, n)), v_hat = v / (1 - std::pow(b2, n));
    mean -= (p.learning_rate * m_hat.array() / (v_hat.array().sqrt() + eps)).matrix();
    es.update(t, f);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(es.mean()[k], mean[k], 2e-6) << "step " << t << " gene " << k;
  }
  // The hand-worked steps are not trivial: each gene moved by about the learning rate.
  EXPECT_GT((mean - start.cast<double>()).cwiseAbs().minCoeff(), 0.005);
}

TEST(EsOptimizer, ClimbsAQuadraticAtTheExpectedRate) {
  const int dim = 20;
  Eigen::VectorXf target = Eigen::VectorXf::LinSpaced(dim, -1.0f, 1.0f);
  EsParameters p;
  p.population = 64;
  p.sigma = 0.05f;
  p.learning_rate = 0.05f;
  EsOptimizer es(Eigen::VectorXf::Zero(dim), p, 5);
  const float start = (es.mean() - target).norm();
  float after50 = 0;
  for (uint64_t t = 0; t < 200; ++t) {
    const Eigen::MatrixXf x = es.samples(t);
    Eigen::VectorXf f(p.population);
    for (int i = 0; i < p.population; ++i) f[i] = -(x.col(i) - target).squaredNorm();
    es.update(t, f);
    if (t == 49) after50 = (es.mean() - target).norm();
  }
  const float end = (es.mean() - target).norm();
  // Adam moves each coordinate by about lr per step while the gradient sign is stable:
  // ~2.6 of distance needs ~20-40 steps; then it settles within a few lr of the optimum.
  EXPECT_LT(after50, 0.35f * start);
  EXPECT_LT(end, 0.1f * start);
}

TEST(EsOptimizer, L2PullsTheMeanTowardsZero) {
  EsParameters p;
  p.population = 8;
  p.learning_rate = 0.05f;
  EsOptimizer plain(Eigen::VectorXf::Constant(4, 1.0f), p, 2);
  p.l2_coefficient = 1.0f;
  EsOptimizer decayed(Eigen::VectorXf::Constant(4, 1.0f), p, 2);
  for (uint64_t t = 0; t < 40; ++t) {  // a flat objective: only the L2 term has a direction
    plain.update(t, Eigen::VectorXf::Zero(8));
    decayed.update(t, Eigen::VectorXf::Zero(8));
  }
  EXPECT_LT(decayed.mean().norm(), 0.5f * plain.mean().norm());
}

TEST(EsOptimizer, SaveLoadContinuesIdentically) {
  EsParameters p;
  p.population = 10;
  EsOptimizer a(Eigen::VectorXf::Constant(5, 0.2f), p, 9);
  Eigen::VectorXf f = Eigen::VectorXf::LinSpaced(10, 0.0f, 1.0f);
  a.update(0, f);
  EsOptimizer b(Eigen::VectorXf::Zero(5), p, 9);
  b.load(a.save());
  a.update(1, f.reverse());
  b.update(1, f.reverse());
  EXPECT_EQ(a.mean(), b.mean());
  EsOptimizer wrong(Eigen::VectorXf::Zero(6), p, 9);
  EXPECT_THROW(wrong.load(a.save()), ConfigError);
}

TEST(EsOptimizer, RestartResetsTheOptimiserState) {
  EsParameters p;
  p.population = 4;
  EsOptimizer es(Eigen::VectorXf::Zero(3), p, 1);
  es.update(0, Eigen::VectorXf::LinSpaced(4, 0.0f, 1.0f));
  es.restart(Eigen::VectorXf::Constant(3, 2.0f));
  EXPECT_EQ(es.steps(), 0u);
  EXPECT_EQ(es.mean(), Eigen::VectorXf::Constant(3, 2.0f));
}

TEST(EsOptimizer, RejectsBadParametersAndScores) {
  EsParameters odd;
  odd.population = 5;
  EXPECT_THROW(EsOptimizer(Eigen::VectorXf::Zero(2), odd, 1), std::invalid_argument);
  EsParameters p;
  p.population = 4;
  EsOptimizer es(Eigen::VectorXf::Zero(2), p, 1);
  EXPECT_THROW(es.update(0, Eigen::VectorXf::Zero(3)), std::invalid_argument);
  Eigen::VectorXf nan = Eigen::VectorXf::Zero(4);
  nan[1] = NAN;
  EXPECT_THROW(es.update(0, nan), std::invalid_argument);
}

}  // namespace
}  // namespace qdfleet
