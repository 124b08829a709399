// SAC's tanh-Gaussian policy and losses against hand-computed values and finite differences,
// the temperature's update direction, determinism and the saved state, and SAC learning the
// discounted linear-quadratic regulator of td3_test.cc from its own exploratory episodes.
#include "common/learning/sac.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "common/memory_tuning.h"
#include "common/learning/sac_losses.h"
#include "common/rng.h"

namespace qdfleet {
namespace {

using MatrixD = Eigen::MatrixXd;
using RowD = Eigen::Matrix<double, 1, Eigen::Dynamic>;

TEST(SacLosses, TheTanhGaussianLogProbabilityIsTheChangeOfVariables) {
  // One action dimension: loc 0.3, raw scale -0.5, eps 0.7, by hand:
  //   scale = log(1 + e^-0.5) + 0.001 = 0.475077 + 0.001, u = 0.3 + scale * 0.7,
  //   log pi = log N(u; 0.3, scale) - log(1 - tanh(u)^2).
  MatrixD out(2, 1);
  out << 0.3, -0.5;
  MatrixD eps(1, 1);
  eps << 0.7;
  const TanhGaussianDraw<double> d = tanh_gaussian_draw<double>(out, eps);
  const double scale = std::log1p(std::exp(-0.5)) + 1e-3;
  const double u = 0.3 + scale * 0.7;
  const double log_normal = -0.5 * 0.49 - std::log(scale) - 0.5 * std::log(2 * M_PI);
  EXPECT_NEAR(d.scale(0, 0), scale, 1e-12);
  EXPECT_NEAR(d.actions(0, 0), std::tanh(u), 1e-12);
  EXPECT_NEAR(d.log_prob(0), log_normal - std::log(1 - std::tanh(u) * std::tanh(u)), 1e-9);
  // Far in the tail, where 1 - tanh^2 underflows, the stable form stays finite.
  out << 30, 2;
  const TanhGaussianDraw<double> tail = tanh_gaussian_draw<double>(out, eps);
  EXPECT_TRUE(std::isfinite(tail.log_prob(0)));
  EXPECT_GT(tail.log_prob(0), 40);  // the density of a pinned action is huge
}

// Small networks in double for the finite differences.
struct Nets {
  nn::Mlp<double> policy{{3, 5, 4}, nn::Output::kLinear};  // 2 actions: loc and raw scale
  nn::Mlp<double> critic{{5, 6, 1}, nn::Output::kLinear};
  Eigen::VectorXd p, c1, c2;
  MatrixD obs, eps;
  Nets() {
    Rng rng(11);
    auto init = [&](const nn::Mlp<double>& net) {
      Eigen::VectorXd v(net.parameter_count());
      for (int i = 0; i < v.size(); ++i) v[i] = 2 * rng.uniform() - 1;
      return v;
    };
    p = init(policy);
    c1 = init(critic);
    c2 = init(critic);
    obs = MatrixD::Random(3, 7);
    eps = MatrixD::Random(2, 7);
  }
};

TEST(SacLosses, TheActorGradientMatchesFiniteDifferences) {
  Nets n;
  const double alpha = 0.37;
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(n.p.size());
  sac_actor_loss<double>(n.policy, n.critic, n.p.data(), n.c1.data(), n.c2.data(), n.obs, n.eps, alpha, grad.data());
  const double h = 1e-6;
  for (int i = 0; i < n.p.size(); ++i) {
    Eigen::VectorXd up = n.p, down = n.p;
    up[i] += h;
    down[i] -= h;
    const double numeric =
        (sac_actor_loss<double>(n.policy, n.critic, up.data(), n.c1.data(), n.c2.data(), n.obs, n.eps, alpha, nullptr) -
         sac_actor_loss<double>(n.policy, n.critic, down.data(), n.c1.data(), n.c2.data(), n.obs, n.eps, alpha,
                                nullptr)) /
        (2 * h);
    EXPECT_NEAR(grad[i], numeric, 1e-6 * std::max(1.0, std::abs(numeric))) << "parameter " << i;
  }
}

TEST(SacLosses, TheActorLossIsAlphaLogPiLessTheSmallerCritic) {
  Nets n;
  const double alpha = 0.5;
  RowD log_prob;
  const double loss = sac_actor_loss<double>(n.policy, n.critic, n.p.data(), n.c1.data(), n.c2.data(), n.obs, n.eps,
                                             alpha, nullptr, &log_prob);
  nn::Mlp<double>::Tape tape;
  n.policy.forward(n.p.data(), n.obs, tape);
  const TanhGaussianDraw<double> d = tanh_gaussian_draw<double>(tape.output(), n.eps);
  MatrixD in(5, 7);
  in.topRows(3) = n.obs;
  in.bottomRows(2) = d.actions;
  n.critic.forward(n.c1.data(), in, tape);
  const MatrixD q1 = tape.output();
  n.critic.forward(n.c2.data(), in, tape);
  double expected = 0;
  for (int b = 0; b < 7; ++b) expected += alpha * d.log_prob(b) - std::min(q1(0, b), tape.output()(0, b));
  EXPECT_NEAR(loss, expected / 7, 1e-12);
  EXPECT_NEAR((log_prob - d.log_prob).norm(), 0, 1e-12);
}

TEST(SacLosses, TheTemperatureLossAndItsGradient) {
  RowD log_prob(3);
  log_prob << -1.0, 0.5, 2.0;  // mean 0.5
  const double target = -1.5;  // -0.5 * 3 actions
  double grad = 0;
  // alpha = e^0.2; loss = alpha * mean(-log pi - target) = alpha * (-0.5 + 1.5).
  const double loss = sac_temperature_loss<double>(0.2, log_prob, target, &grad);
  EXPECT_NEAR(loss, std::exp(0.2) * 1.0, 1e-12);
  const double h = 1e-6;
  const double numeric = (sac_temperature_loss<double>(0.2 + h, log_prob, target, nullptr) -
                          sac_temperature_loss<double>(0.2 - h, log_prob, target, nullptr)) /
                         (2 * h);
  EXPECT_NEAR(grad, numeric, 1e-8);
}

TEST(SacLosses, TheCriticTargetsCarryTheEntropyBonusAndStopAtTermination) {
  Eigen::VectorXd r(2), done(2);
  r << 1.0, -2.0;
  done << 0.0, 1.0;
  RowD q1(2), q2(2), lp(2);
  q1 << 3.0, 5.0;
  q2 << 4.0, 1.0;
  lp << -0.5, 7.0;
  // y0 = 2 * 1 + 0.9 * (min(3, 4) - 0.2 * -0.5) = 2 + 0.9 * 3.1; y1 = 2 * -2 (terminated).
  const Eigen::VectorXd y = sac_critic_targets<double>(r, done, q1, q2, lp, 0.2, 0.9, 2.0);
  EXPECT_NEAR(y[0], 2 + 0.9 * 3.1, 1e-12);
  EXPECT_NEAR(y[1], -4, 1e-12);
}

ReplayBuffer random_buffer(int obs_dim, int action_dim) {
  ReplayBuffer buffer(1000, obs_dim, action_dim);
  for (int e = 0; e < 20; ++e) {
    Trajectory t;
    t.obs = Eigen::MatrixXf::Random(obs_dim, 11);
    t.actions = Eigen::MatrixXf::Random(action_dim, 10);
    t.rewards = Eigen::VectorXf::Random(10);
    t.terminated = e % 3 == 0;
    buffer.add(t);
  }
  return buffer;
}

SacSettings small_settings() {
  SacSettings s;
  s.policy_hidden = {16, 16};
  s.critic_hidden = {16, 16};
  s.batch_size = 32;
  return s;
}

TEST(Sac, TheTemperatureFallsWhileThePolicyIsMoreRandomThanTheTarget) {
  // A fresh policy's entropy is far above -0.5 per action: alpha must shrink each step.
  const ReplayBuffer buffer = random_buffer(2, 2);
  Sac sac(2, 2, small_settings(), 4);
  EXPECT_DOUBLE_EQ(sac.alpha(), 1.0);
  EXPECT_DOUBLE_EQ(sac.target_entropy(), -1.0);
  double before = sac.alpha();
  for (int i = 0; i < 5; ++i) {
    sac.train_step(buffer, derive_key(9, i));
    EXPECT_LT(sac.alpha(), before);
    before = sac.alpha();
  }
  // Adam's first step moves log_alpha by the learning rate.
  Sac fresh(2, 2, small_settings(), 4);
  fresh.train_step(buffer, 1);
  EXPECT_NEAR(std::log(fresh.alpha()), -3e-4, 1e-7);
}

TEST(Sac, TrainingIsDeterministicAndTheStateRoundTrips) {
  const ReplayBuffer buffer = random_buffer(2, 1);
  SacSettings s = small_settings();
  Sac a(2, 1, s, 3), b(2, 1, s, 3);
  for (int i = 0; i < 20; ++i) a.train_step(buffer, derive_key(5, i));
  for (int i = 0; i < 10; ++i) b.train_step(buffer, derive_key(5, i));
  Sac c(2, 1, s, 99);
  c.load(b.save());
  for (int i = 10; i < 20; ++i) c.train_step(buffer, derive_key(5, i));
  EXPECT_EQ(c.digest(), a.digest());
  EXPECT_NE(b.digest(), a.digest());
  EXPECT_EQ(a.steps(), 20);
  s.critic_hidden = {8, 8};
  Sac other(2, 1, s, 3);
  EXPECT_THROW(other.load(a.save()), std::runtime_error);
  std::string cut = a.save();
  cut.resize(cut.size() - 3);
  EXPECT_THROW(c.load(cut), std::runtime_error);
  EXPECT_EQ(Sac::state_bytes(2, 1, small_settings()),
            4 * (3 * static_cast<uint64_t>(a.policy().size()) + 8 * a.critic1().size() + 3));
}

// The regulator of td3_test.cc: s' = s + a, r = -(s^2 + a^2), discount 0.9.
constexpr double kDiscount = 0.9;

double optimal_gain() {
  double p = 1;
  for (int i = 0; i < 1000; ++i) p = 1 + kDiscount * p - std::pow(kDiscount * p, 2) / (1 + kDiscount * p);
  return kDiscount * p / (1 + kDiscount * p);
}

double mean_return(const std::function<double(double)>& policy) {
  double total = 0;
  int starts = 0;
  for (int i = 0; i <= 20; ++i, ++starts) {
    double s = -1 + 0.1 * i, discount = 1;
    for (int t = 0; t < 60; ++t) {
      const double a = policy(s);
      total += discount * -(s * s + a * a);
      s += a;
      discount *= kDiscount;
    }
  }
  return total / starts;
}

// The policy's outputs (loc, raw scale) at s.
Eigen::Vector2f outputs(const Sac& sac, float s) {
  nn::Mlp<float>::Tape tape;
  sac.policy_net().forward(sac.policy().data(), Eigen::MatrixXf::Constant(1, 1, s), tape);
  return tape.output().col(0);
}

TEST(Sac, LearnsTheDiscountedLinearQuadraticRegulatorFromItsOwnExploration) {
  keep_large_buffers_in_the_heap();
  SacSettings settings;
  settings.policy_hidden = {32, 32};
  settings.critic_hidden = {64, 64};
  settings.discount = kDiscount;
  settings.batch_size = 128;
  settings.policy_learning_rate = settings.critic_learning_rate = settings.alpha_learning_rate = 1e-3;
  Sac sac(1, 1, settings, 42);
  ReplayBuffer buffer(100000, 1, 1);
  Rng rng(7);
  // Episodes of 10 steps from the stochastic policy: a = tanh(loc + scale * eps).
  auto explore = [&] {
    Trajectory t;
    t.obs.resize(1, 11);
    t.actions.resize(1, 10);
    t.rewards.resize(10);
    float s = static_cast<float>(2 * rng.uniform() - 1);
    for (int i = 0; i < 10; ++i) {
      const Eigen::Vector2f o = outputs(sac, s);
      float eps;
      rng.normals(&eps, 1);
      const float a = std::tanh(o[0] + (softplus(o[1]) + static_cast<float>(kSacMinScale)) * eps);
      t.obs(0, i) = s;
      t.actions(0, i) = a;
      t.rewards[i] = -(s * s + a * a);
      s += a;
    }
    t.obs(0, 10) = s;
    return t;
  };
  for (int round = 0; round < 20; ++round) {
    for (int e = 0; e < 20; ++e) buffer.add(explore());
    for (int i = 0; i < 100; ++i) sac.train_step(buffer, derive_key(1, round, i));
  }
  const double k = optimal_gain();
  const double optimal = mean_return([&](double s) { return -k * s; });
  const double nothing = mean_return([](double) { return 0.0; });
  const double learned = mean_return([&](double s) { return std::tanh(outputs(sac, static_cast<float>(s))[0]); });
  const double share = (learned - nothing) / (optimal - nothing);
  std::printf("optimal %.4f, zero policy %.4f, SAC (tanh(loc)) %.4f: %.1f %% of the optimal improvement; alpha %.4f\n",
              optimal, nothing, learned, 100 * share, sac.alpha());
  EXPECT_GE(share, 0.9);
}

}  // namespace
}  // namespace qdfleet
