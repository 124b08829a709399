// TD3 on a problem whose optimum is known: a discounted scalar linear-quadratic regulator
//   s' = s + a,  r = -(s^2 + a^2),  gamma = 0.9,
// whose optimal policy is a = -k s with k from the discounted Riccati equation. TD3 learns
// from exploratory episodes and, within 1,500 updates, must reach >= 95 % of the optimal
// policy's improvement over doing nothing (six seeds gave 97.9-99.3 %).
#include "common/learning/td3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "common/memory_tuning.h"
#include "common/rng.h"

namespace qdfleet {
namespace {

constexpr double kDiscount = 0.9;
constexpr int kHorizon = 60;  // 0.9^60 < 0.002: the tail beyond it is negligible

// P = q + g P - (g P)^2 / (r + g P), k = g P / (r + g P) for A = B = q = r = 1.
double optimal_gain() {
  double p = 1;
  for (int i = 0; i < 1000; ++i) p = 1 + kDiscount * p - std::pow(kDiscount * p, 2) / (1 + kDiscount * p);
  return kDiscount * p / (1 + kDiscount * p);
}

// Discounted return from each start state, averaged.
template <class Policy>
double mean_return(Policy&& policy, const std::vector<double>& starts) {
  double total = 0;
  for (double s0 : starts) {
    double s = s0, discount = 1;
    for (int t = 0; t < kHorizon; ++t) {
      const double a = policy(s);
      total += discount * -(s * s + a * a);
      s += a;
      discount *= kDiscount;
    }
  }
  return total / static_cast<double>(starts.size());
}

Trajectory episode(double s0, int steps, const std::function<float(float)>& act) {
  Trajectory t;
  t.obs.resize(1, steps + 1);
  t.actions.resize(1, steps);
  t.rewards.resize(steps);
  float s = static_cast<float>(s0);
  for (int i = 0; i < steps; ++i) {
    const float a = std::max(-1.0f, std::min(1.0f, act(s)));
    t.obs(0, i) = s;
    t.actions(0, i) = a;
    t.rewards[i] = -(s * s + a * a);
    s += a;
  }
  t.obs(0, steps) = s;
  return t;  // truncated: the state goes on
}

Td3Settings lqr_settings() {
  Td3Settings s;
  s.policy_hidden = {32, 32};
  s.critic_hidden = {64, 64};
  s.discount = kDiscount;
  s.batch_size = 128;
  s.critic_learning_rate = 1e-3;
  s.greedy_learning_rate = 1e-3;
  return s;
}

float act(const Td3& td3, const Eigen::VectorXf& policy, float s) {
  nn::Mlp<float>::Tape tape;
  td3.policy_net().forward(policy.data(), Eigen::MatrixXf::Constant(1, 1, s), tape);
  return tape.output()(0, 0);
}

TEST(Td3, SolvesADiscountedLinearQuadraticRegulator) {
  keep_large_buffers_in_the_heap();  // as the programs do: no mmap churn per training step
  const double k = optimal_gain();
  // Closed form: x = g P solves x^2 - 0.8 x - 0.9 = 0, k = x / (1 + x).
  const double x = (0.8 + std::sqrt(0.64 + 3.6)) / 2;
  ASSERT_NEAR(k, x / (1 + x), 1e-9);
  // TD3's own critic size (256-256) and policy noise; a faster learning rate for a small problem.
  Td3Settings settings = lqr_settings();
  settings.critic_hidden = {256, 256};
  Td3 td3(1, 1, settings, 42);
  ReplayBuffer buffer(100000, 1, 1);
  Rng rng(7);
  // Exploration: random actions, then the greedy policy with Gaussian noise.
  for (int e = 0; e < 100; ++e)
    buffer.add(episode(2 * rng.uniform() - 1, 10, [&](float) { return static_cast<float>(2 * rng.uniform() - 1); }));
  for (int round = 0; round < 15; ++round) {
    for (int e = 0; e < 20; ++e) {
      const Eigen::VectorXf policy = td3.greedy_policy();
      buffer.add(episode(2 * rng.uniform() - 1, 10, [&](float s) {
        float noise;
        rng.normals(&noise, 1);
        return act(td3, policy, s) + 0.2f * noise;
      }));
    }
    for (int i = 0; i < 100; ++i) td3.train_step(buffer, derive_key(1, round, i));
  }
  std::vector<double> starts;
  for (int i = 0; i <= 20; ++i) starts.push_back(-1 + 0.1 * i);
  const double optimal = mean_return([&](double s) { return -k * s; }, starts);
  const double nothing = mean_return([](double) { return 0.0; }, starts);
  const Eigen::VectorXf policy = td3.greedy_policy();
  const double learned = mean_return([&](double s) { return act(td3, policy, static_cast<float>(s)); }, starts);
  const double share = (learned - nothing) / (optimal - nothing);
  std::printf("optimal %.4f, zero policy %.4f, TD3 %.4f: %.1f %% of the optimal improvement\n",
              optimal, nothing, learned, 100 * share);
  EXPECT_GE(share, 0.95);
  EXPECT_EQ(td3.steps(), 1500);
}

TEST(Td3, PolicyImprovementRaisesTheCriticsValue) {
  // With a trained critic, improve_policy moves a random policy toward higher Q1.
  Td3 td3(1, 1, lqr_settings(), 5);
  ReplayBuffer buffer(10000, 1, 1);
  Rng rng(9);
  for (int e = 0; e < 200; ++e)
    buffer.add(episode(2 * rng.uniform() - 1, 10, [&](float) { return static_cast<float>(2 * rng.uniform() - 1); }));
  for (int i = 0; i < 1500; ++i) td3.train_step(buffer, derive_key(2, i));
  Td3 fresh(1, 1, lqr_settings(), 77);
  const Eigen::VectorXf start = fresh.greedy_policy();
  const Eigen::VectorXf better = td3.improve_policy(start, 100, 1e-3, buffer, 3);
  const TransitionBatch b = buffer.sample(1000, 4);
  auto value = [&](const Eigen::VectorXf& p) {
    nn::Mlp<float>::Tape tape;
    td3.policy_net().forward(p.data(), b.obs, tape);
    nn::Mlp<float>::Tape q;
    td3.critic_net().forward(td3.critic1().data(), critic_inputs(b.obs, tape.output()), q);
    return q.output().mean();
  };
  EXPECT_GT(value(better), value(start));
  // The same call gives the same policy (no hidden state, keyed batches).
  EXPECT_EQ(td3.improve_policy(start, 100, 1e-3, buffer, 3), better);
}

TEST(Td3, TerminationEndsTheBootstrapAndTruncationDoesNot) {
  // One-step episodes of reward 1: terminated, Q(s, a) = 1; truncated, the critic
  // bootstraps from the next state and its values climb toward 1 / (1 - gamma).
  auto mean_q = [](bool terminated) {
    Td3Settings s;
    s.policy_hidden = {8};
    s.critic_hidden = {16, 16};
    s.batch_size = 32;
    s.critic_learning_rate = 1e-3;
    s.discount = 0.9;
    Td3 td3(2, 1, s, 4);
    ReplayBuffer buffer(1000, 2, 1);
    Rng rng(3);
    for (int e = 0; e < 200; ++e) {
      Trajectory t;
      t.obs = Eigen::MatrixXf::NullaryExpr(2, 2, [&] { return static_cast<float>(rng.uniform()); });
      t.actions = Eigen::MatrixXf::NullaryExpr(1, 1, [&] { return static_cast<float>(2 * rng.uniform() - 1); });
      t.rewards = Eigen::VectorXf::Ones(1);
      t.terminated = terminated;
      buffer.add(t);
    }
    for (int i = 0; i < 2000; ++i) td3.train_step(buffer, derive_key(9, i));
    const TransitionBatch b = buffer.sample(500, 1);
    nn::Mlp<float>::Tape q;
    td3.critic_net().forward(td3.critic1().data(), critic_inputs(b.obs, b.actions), q);
    return q.output().mean();
  };
  EXPECT_NEAR(mean_q(true), 1.0f, 0.1f);
  EXPECT_GT(mean_q(false), 2.0f);
}

TEST(Td3, ARelabelledBatchIsLearntAsIfItsRewardsWereStored) {
  // QD-PG's diversity critic: rewards rewritten from the state descriptors at training time
  // teach the learner exactly what a buffer holding those rewards would.
  ReplayBuffer stored(1000, 2, 1, 1), relabelled_source(1000, 2, 1, 1);
  for (int e = 0; e < 20; ++e) {
    Trajectory t;
    t.obs = Eigen::MatrixXf::Random(2, 6);
    t.actions = Eigen::MatrixXf::Random(1, 5);
    t.states = Eigen::MatrixXf::Random(1, 6);
    t.rewards = Eigen::VectorXf::Random(5);
    t.terminated = false;
    relabelled_source.add(t);
    t.rewards = t.states.leftCols(5).row(0).transpose().array().square();
    stored.add(t);
  }
  Td3Settings s = lqr_settings();
  Td3 a(2, 1, s, 3), b(2, 1, s, 3), c(2, 1, s, 3);
  const Td3::Relabel square_of_state = [](TransitionBatch& batch) {
    batch.rewards = batch.states.row(0).transpose().array().square();
  };
  for (int i = 0; i < 10; ++i) {
    a.train_step(stored, derive_key(5, i));
    b.train_step(relabelled_source, derive_key(5, i), square_of_state);
    c.train_step(relabelled_source, derive_key(5, i));
  }
  EXPECT_EQ(a.digest(), b.digest());
  EXPECT_NE(a.digest(), c.digest());
}

TEST(Td3, TrainingIsDeterministicAndTheStateRoundTrips) {
  ReplayBuffer buffer(1000, 2, 1);
  Rng rng(1);
  for (int e = 0; e < 20; ++e) {
    Trajectory t;
    t.obs = Eigen::MatrixXf::Random(2, 11);
    t.actions = Eigen::MatrixXf::Random(1, 10);
    t.rewards = Eigen::VectorXf::Random(10);
    t.terminated = e % 3 == 0;
    buffer.add(t);
  }
  Td3Settings s = lqr_settings();
  Td3 a(2, 1, s, 3), b(2, 1, s, 3);
  for (int i = 0; i < 20; ++i) a.train_step(buffer, derive_key(5, i));
  for (int i = 0; i < 10; ++i) b.train_step(buffer, derive_key(5, i));
  Td3 c(2, 1, s, 99);
  c.load(b.save());
  for (int i = 10; i < 20; ++i) c.train_step(buffer, derive_key(5, i));
  EXPECT_EQ(c.digest(), a.digest());
  EXPECT_NE(b.digest(), a.digest());
  // Another shape refuses the state.
  s.critic_hidden = {32, 32};
  Td3 other(2, 1, s, 3);
  EXPECT_THROW(other.load(a.save()), std::runtime_error);
  std::string cut = a.save();
  cut.resize(cut.size() - 3);
  EXPECT_THROW(c.load(cut), std::runtime_error);
}

}  // namespace
}  // namespace qdfleet
