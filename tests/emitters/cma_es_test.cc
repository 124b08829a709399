// CMA-ES against hand-computed first updates and against published behaviour: Hansen's
// reference figures for testing an implementation (cma-es.github.io, "Testing your own
// source code": x0 = 0.1, sigma0 = 0.1, 10-D, default parameters: the sphere to 1e-9 in
// 1,000-1,200 evaluations, the ellipsoid of condition 1e6 and Rosenbrock to 1e-8 in
// 5,000-6,000), and sep-CMA-ES on the separable ellipsoid (Ros & Hansen 2008, Table 3:
// 5.4e3 evaluations in 20-D to 1e-9 from x0 = 1, sigma0 = 1).
// ctest: qdfleet_emitters
#include "master/emitters/cma_es.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <vector>

#include "common/config_error.h"

namespace qdfleet {
namespace {

using Function = std::function<double(const Eigen::VectorXd&)>;

double sphere(const Eigen::VectorXd& x) { return x.squaredNorm(); }
double ellipsoid(const Eigen::VectorXd& x) {
  const int n = static_cast<int>(x.size());
  double f = 0;
  for (int i = 0; i < n; ++i) f += std::pow(1e6, i / (n - 1.0)) * x[i] * x[i];
  return f;
}
double rosenbrock(const Eigen::VectorXd& x) {
  double f = 0;
  for (int i = 0; i + 1 < x.size(); ++i)
    f += 100 * std::pow(x[i] * x[i] - x[i + 1], 2) + std::pow(x[i] - 1, 2);
  return f;
}

// Evaluations until a generation's best value is below `target` (-1: not within `budget`).
int evaluations_to(const Function& f, double target, CmaEs& es, int budget) {
  for (int used = 0; used < budget;) {
    const Eigen::MatrixXd& x = es.ask();
    Eigen::VectorXd values(x.cols());
    for (int k = 0; k < x.cols(); ++k) values[k] = f(x.col(k));
    used += static_cast<int>(x.cols());
    if (values.minCoeff() < target) return used;
    es.tell_values(values);
  }
  return -1;
}

int median_evaluations(const Function& f, double target, int n, double x0, double sigma, bool separable,
                       int budget) {
  std::vector<int> runs;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    CmaParameters p;
    p.sigma = sigma;
    p.separable = separable;
    CmaEs es(Eigen::VectorXd::Constant(n, x0), p, seed);
    const int used = evaluations_to(f, target, es, budget);
    runs.push_back(used < 0 ? budget * 10 : used);
  }
  std::sort(runs.begin(), runs.end());
  std::printf("  median of 5 seeds: %d evaluations (runs %d..%d)\n", runs[2], runs.front(), runs.back());
  return runs[2];
}

TEST(CmaEs, DefaultConstantsAreTheTutorials) {
  CmaParameters p;
  CmaEs es(Eigen::VectorXd::Zero(10), p, 1);
  EXPECT_EQ(es.population(), 10);  // 4 + floor(3 ln 10)
  EXPECT_EQ(es.parents(), 5);
  EXPECT_NEAR(es.weights().sum(), 1.0, 1e-12);
  EXPECT_TRUE(std::is_sorted(es.weights().data(), es.weights().data() + 5, std::greater<double>()));
  EXPECT_NEAR(es.mu_eff(), 3.1672, 1e-4);  // (sum w')^2 / sum w'^2 for lambda 10
  CmaEs big(Eigen::VectorXd::Zero(1000), p, 1);
  EXPECT_EQ(big.population(), 24);
}

// One generation by hand, n = 2, lambda = 6, from the identity covariance (so C^(-1/2) y_w
// is y_w): the constants, then every formula of the update, written out here on their own.
TEST(CmaEs, FirstUpdateMatchesTheFormulasByHand) {
  CmaParameters p;
  p.population = 6;
  p.sigma = 0.5;
  CmaEs es(Eigen::Vector2d(1.0, -1.0), p, 7);
  const Eigen::MatrixXd x = es.ask();
  // The ranking: by the first coordinate, descending (any ranking will do).
  std::vector<int> order{0, 1, 2, 3, 4, 5};
  std::sort(order.begin(), order.end(), [&](int a, int b) { return x(0, a) > x(0, b); });

  const double n = 2, lambda = 6;
  const double w1 = std::log(3.5) - std::log(1.0), w2 = std::log(3.5) - std::log(2.0),
               w3 = std::log(3.5) - std::log(3.0);
  const double w[3] = {w1 / (w1 + w2 + w3), w2 / (w1 + w2 + w3), w3 / (w1 + w2 + w3)};
  EXPECT_NEAR(w[0], 0.63704, 1e-5);
  EXPECT_NEAR(w[2], 0.07838, 1e-5);
  const double mu_eff = 1 / (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  EXPECT_NEAR(mu_eff, 2.02861, 1e-5);
  EXPECT_NEAR(es.mu_eff(), mu_eff, 1e-12);
  const double cs = (mu_eff + 2) / (n + mu_eff + 5);
  const double ds = 1 + 2 * std::max(0.0, std::sqrt((mu_eff - 1) / (n + 1)) - 1) + cs;
  const double cc = (4 + mu_eff / n) / (n + 4 + 2 * mu_eff / n);
  const double c1 = 2 / ((n + 1.3) * (n + 1.3) + mu_eff);
  const double cmu = std::min(1 - c1, 2 * (mu_eff - 2 + 1 / mu_eff) / ((n + 2) * (n + 2) + mu_eff));
  const double chi = std::sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n));
  (void)lambda;

  const Eigen::Vector2d m0(1.0, -1.0);
  Eigen::Vector2d y_w = Eigen::Vector2d::Zero();
  Eigen::Matrix2d rank_mu = Eigen::Matrix2d::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d y = (x.col(order[i]) - m0) / 0.5;
    y_w += w[i] * y;
    rank_mu += w[i] * y * y.transpose();
  }
  const Eigen::Vector2d m1 = m0 + 0.5 * y_w;
  const Eigen::Vector2d ps = std::sqrt(cs * (2 - cs) * mu_eff) * y_w;
  const bool hs = ps.norm() / std::sqrt(1 - std::pow(1 - cs, 2)) < (1.4 + 2 / (n + 1)) * chi;
  const Eigen::Vector2d pc = (hs ? std::sqrt(cc * (2 - cc) * mu_eff) : 0.0) * y_w;
  const double delta = hs ? 0 : cc * (2 - cc);
  const Eigen::Matrix2d c = (1 + c1 * delta - c1 - cmu) * Eigen::Matrix2d::Identity() + c1 * pc * pc.transpose() +
                            cmu * rank_mu;
  const double sigma = 0.5 * std::exp(cs / ds * (ps.norm() / chi - 1));

  es.tell(order);
  EXPECT_LT((es.mean() - m1).norm(), 1e-12);
  EXPECT_LT((es.covariance() - c).norm(), 1e-12);
  EXPECT_NEAR(es.sigma(), sigma, 1e-12);
  EXPECT_EQ(es.generation(), 1u);
}

TEST(CmaEs, SeparableFirstUpdateKeepsADiagonalWithFasterRates) {
  CmaParameters p;
  p.population = 6;
  p.separable = true;
  CmaEs es(Eigen::Vector3d(0, 0, 0), p, 3);
  const Eigen::MatrixXd x = es.ask();
  es.tell({5, 4, 3, 2, 1, 0});
  EXPECT_EQ(es.covariance().cols(), 1);
  const double n = 3, mu_eff = es.mu_eff();
  const double c1 = 2 / ((n + 1.3) * (n + 1.3) + mu_eff) * (n + 2) / 3;
  const double cmu = std::min(1 - c1, 2 * (mu_eff - 2 + 1 / mu_eff) / ((n + 2) * (n + 2) + mu_eff) * (n + 2) / 3);
  const double cs = (mu_eff + 2) / (n + mu_eff + 5), cc = (4 + mu_eff / n) / (n + 4 + 2 * mu_eff / n);
  Eigen::Vector3d y_w = Eigen::Vector3d::Zero(), rank_mu = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d y = x.col(5 - i) / 0.5;
    y_w += es.weights()[i] * y;
    rank_mu += es.weights()[i] * y.cwiseAbs2();
  }
  const Eigen::Vector3d ps = std::sqrt(cs * (2 - cs) * mu_eff) * y_w;
  const double chi = std::sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n));
  ASSERT_LT(ps.norm() / std::sqrt(1 - std::pow(1 - cs, 2)), (1.4 + 2 / (n + 1)) * chi);  // h_sigma = 1
  const Eigen::Vector3d pc = std::sqrt(cc * (2 - cc) * mu_eff) * y_w;
  const Eigen::Vector3d diag = (1 - c1 - cmu) * Eigen::Vector3d::Ones() + c1 * pc.cwiseAbs2() + cmu * rank_mu;
  EXPECT_LT((es.covariance().col(0) - diag).norm(), 1e-12);
}

TEST(CmaEs, SphereIn10DTakesTheReferenceEvaluations) {
  const int median = median_evaluations(sphere, 1e-9, 10, 0.1, 0.1, false, 5000);
  EXPECT_GE(median, 900);
  EXPECT_LE(median, 1300);  // reference: 1,000-1,200
}

TEST(CmaEs, EllipsoidIn10DTakesTheReferenceEvaluations) {
  const int median = median_evaluations(ellipsoid, 1e-8, 10, 0.1, 0.1, false, 20000);
  EXPECT_GE(median, 4500);
  EXPECT_LE(median, 6600);  // reference: 5,000-6,000
}

TEST(CmaEs, RosenbrockIn10DTakesTheReferenceEvaluations) {
  const int median = median_evaluations(rosenbrock, 1e-8, 10, 0.1, 0.1, false, 20000);
  EXPECT_GE(median, 4500);
  EXPECT_LE(median, 6600);  // reference: 5,000-6,000
}

// On a separable function the diagonal variant learns the scaling (n + 2) / 3 times faster.
TEST(CmaEs, SeparableVariantSolvesTheSeparableEllipsoidFaster) {
  const int sep = median_evaluations(ellipsoid, 1e-9, 20, 1.0, 1.0, true, 40000);
  EXPECT_GE(sep, 4500);
  EXPECT_LE(sep, 7000);  // Ros & Hansen: 5.4e3
  const int full = median_evaluations(ellipsoid, 1e-9, 20, 1.0, 1.0, false, 40000);
  EXPECT_LT(sep, full);
}

TEST(CmaEs, StopsOnFlatValuesAndOnAShrunkDistribution) {
  CmaEs flat(Eigen::VectorXd::Zero(5), CmaParameters{}, 1);
  int generations = 0;
  while (flat.stop() == CmaStop::kNone && generations < 1000) {
    flat.ask();
    flat.tell_values(Eigen::VectorXd::Constant(flat.population(), 3.0));
    ++generations;
  }
  EXPECT_EQ(flat.stop(), CmaStop::kTolFun);
  EXPECT_EQ(generations, 10 + static_cast<int>(std::ceil(30.0 * 5 / flat.population())));

  // A ranking without values (CMA-ME) on the sphere: the distribution shrinks to tol_x.
  CmaParameters p;
  p.tol_x = 1e-6;
  CmaEs ranked(Eigen::VectorXd::Constant(5, 1.0), p, 2);
  for (generations = 0; ranked.stop() == CmaStop::kNone && generations < 5000; ++generations) {
    const Eigen::MatrixXd& x = ranked.ask();
    std::vector<int> order(static_cast<size_t>(x.cols()));
    for (int k = 0; k < x.cols(); ++k) order[static_cast<size_t>(k)] = k;
    std::sort(order.begin(), order.end(), [&](int a, int b) { return sphere(x.col(a)) < sphere(x.col(b)); });
    ranked.tell(order);
  }
  EXPECT_EQ(ranked.stop(), CmaStop::kTolX);
  EXPECT_LT(sphere(ranked.mean()), 1e-9);
}

TEST(CmaEs, StopsOnAnIllConditionedCovariance) {
  CmaParameters p;
  p.max_condition = 1e3;
  CmaEs es(Eigen::VectorXd::Constant(10, 0.1), p, 4);
  for (int g = 0; g < 2000 && es.stop() == CmaStop::kNone; ++g) {
    const Eigen::MatrixXd& x = es.ask();
    Eigen::VectorXd v(x.cols());
    for (int k = 0; k < x.cols(); ++k) v[k] = ellipsoid(x.col(k));
    es.tell_values(v);
  }
  EXPECT_EQ(es.stop(), CmaStop::kConditionCov);
  EXPECT_GT(es.condition_number(), 1e3);
}

TEST(CmaEs, SamplesDependOnKeyRestartAndGenerationOnly) {
  CmaEs a(Eigen::VectorXd::Zero(4), CmaParameters{}, 9), b(Eigen::VectorXd::Zero(4), CmaParameters{}, 9);
  const Eigen::MatrixXd first = a.ask();
  EXPECT_EQ(first, b.ask());
  EXPECT_EQ(first, a.ask());  // the same until tell
  a.restart(Eigen::VectorXd::Zero(4), CmaParameters{}.sigma, 2 * a.population());  // IPOP
  EXPECT_EQ(a.restarts(), 1);
  EXPECT_EQ(a.population(), 2 * b.population());
  EXPECT_EQ(a.generation(), 0u);
  EXPECT_FALSE(a.ask().leftCols(b.population()).isApprox(first));
}

TEST(CmaEs, ALoadedStateContinuesExactly) {
  for (bool separable : {false, true}) {
    CmaParameters p;
    p.separable = separable;
    CmaEs a(Eigen::VectorXd::Constant(6, 0.5), p, 11);
    auto step = [](CmaEs& es) {
      const Eigen::MatrixXd& x = es.ask();
      Eigen::VectorXd v(x.cols());
      for (int k = 0; k < x.cols(); ++k) v[k] = rosenbrock(x.col(k));
      es.tell_values(v);
    };
    for (int g = 0; g < 25; ++g) step(a);
    CmaEs b(Eigen::VectorXd::Zero(6), p, 11);
    b.load(a.save());
    for (int g = 0; g < 10; ++g) {
      step(a);
      step(b);
    }
    EXPECT_EQ(a.mean(), b.mean());
    EXPECT_EQ(a.sigma(), b.sigma());
    EXPECT_EQ(a.covariance(), b.covariance());
    EXPECT_EQ(a.stop(), b.stop());
    CmaEs other(Eigen::VectorXd::Zero(7), p, 11);
    EXPECT_THROW(other.load(a.save()), ConfigError);
  }
}

TEST(CmaEs, BadInputIsRefused) {
  CmaParameters p;
  EXPECT_THROW(CmaEs(Eigen::VectorXd(), p, 1), std::invalid_argument);
  p.sigma = 0;
  EXPECT_THROW(CmaEs(Eigen::VectorXd::Zero(3), p, 1), std::invalid_argument);
  p.sigma = 0.5;
  p.population = 1;
  EXPECT_THROW(CmaEs(Eigen::VectorXd::Zero(3), p, 1), std::invalid_argument);
  p.population = 0;
  CmaEs es(Eigen::VectorXd::Zero(3), p, 1);
  EXPECT_THROW(es.tell({0, 1, 2}), std::invalid_argument);  // before ask
  es.ask();
  EXPECT_THROW(es.tell({0}), std::invalid_argument);        // fewer than mu
  EXPECT_THROW(es.tell({0, 0, 1}), std::invalid_argument);  // not distinct
  EXPECT_THROW(es.tell({0, 1, 99}), std::invalid_argument);
  EXPECT_THROW(es.tell_values(Eigen::VectorXd::Constant(es.population(), NAN)), std::invalid_argument);
  EXPECT_DOUBLE_EQ(CmaEs::state_bytes(1000, false), 8 * (2e6 + 8e3));
}

}  // namespace
}  // namespace qdfleet
