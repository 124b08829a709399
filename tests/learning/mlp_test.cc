// The networks' backward passes against central finite differences (double), Adam against
// hand-computed steps, and the parameter layout against the policy genotype's.
#include "common/learning/mlp.h"

#include <gtest/gtest.h>

#include "common/learning/adam.h"
#include "common/rng.h"
#include "common/tasks/policy_mlp.h"
#include "common/learning/td3_losses.h"

namespace qdfleet {
namespace {

using Net = nn::Mlp<double>;
using Matrix = Net::Matrix;
using Vector = Eigen::VectorXd;

Vector random_vector(int n, uint64_t key, double scale = 1.0) {
  Rng rng(key);
  Vector v(n);
  for (int i = 0; i < n; ++i) v[i] = scale * (2 * rng.uniform() - 1);
  return v;
}

Matrix random_matrix(int rows, int cols, uint64_t key, double scale = 1.0) {
  const Vector v = random_vector(rows * cols, key, scale);
  return Eigen::Map<const Matrix>(v.data(), rows, cols);
}

// Max over components of |analytic - numeric| / max(|analytic|, |numeric|, 1e-6).
double relative_error(const Vector& analytic, const Vector& numeric) {
  double worst = 0;
  for (int i = 0; i < analytic.size(); ++i) {
    const double scale = std::max({std::abs(analytic[i]), std::abs(numeric[i]), 1e-6});
    worst = std::max(worst, std::abs(analytic[i] - numeric[i]) / scale);
  }
  return worst;
}

// Central differences of f at x.
template <class F>
Vector numeric_gradient(F f, Vector x, double h = 1e-6) {
  Vector g(x.size());
  for (int i = 0; i < x.size(); ++i) {
    const double keep = x[i];
    x[i] = keep + h;
    const double up = f(x);
    x[i] = keep - h;
    const double down = f(x);
    x[i] = keep;
    g[i] = (up - down) / (2 * h);
  }
  return g;
}

// L = sum(C .* net(x)) for a fixed random C: dL/dy = C exercises every output.
void check_network(const std::vector<int>& sizes, nn::Output output) {
  const Net net(sizes, output);
  const int batch = 7;
  const Vector params = random_vector(net.parameter_count(), 11, 0.8);
  const Matrix x = random_matrix(net.input_dim(), batch, 12, 1.5);
  const Matrix c = random_matrix(net.output_dim(), batch, 13);
  auto loss_of_params = [&](const Vector& p) {
    Net::Tape tape;
    net.forward(p.data(), x, tape);
    return tape.output().cwiseProduct(c).sum();
  };
  auto loss_of_input = [&](const Vector& flat) {
    Net::Tape tape;
    net.forward(params.data(), Eigen::Map<const Matrix>(flat.data(), x.rows(), x.cols()), tape);
    return tape.output().cwiseProduct(c).sum();
  };
  Net::Tape tape;
  net.forward(params.data(), x, tape);
  Vector grad = Vector::Zero(net.parameter_count());
  Matrix dx;
  net.backward(params.data(), tape, c, grad.data(), &dx);
  EXPECT_LT(relative_error(grad, numeric_gradient(loss_of_params, params)), 1e-6);
  const Vector flat_x = Eigen::Map<const Vector>(x.data(), x.size());
  EXPECT_LT(relative_error(Eigen::Map<const Vector>(dx.data(), dx.size()),
                           numeric_gradient(loss_of_input, flat_x)),
            1e-6);
}

TEST(Mlp, BackwardMatchesFiniteDifferencesForEveryLayerShape) {
  check_network({3, 2}, nn::Output::kLinear);        // one linear layer
  check_network({3, 2}, nn::Output::kTanh);          // one tanh layer
  check_network({4, 6, 5, 2}, nn::Output::kTanh);    // ReLU, ReLU, tanh (a policy)
  check_network({5, 8, 8, 1}, nn::Output::kLinear);  // ReLU, ReLU, linear (a critic)
}

TEST(Mlp, BackwardAddsToTheGradient) {
  const Net net({2, 3, 1}, nn::Output::kLinear);
  const Vector params = random_vector(net.parameter_count(), 1);
  Net::Tape tape;
  net.forward(params.data(), random_matrix(2, 4, 2), tape);
  Vector once = Vector::Zero(net.parameter_count());
  net.backward(params.data(), tape, Matrix::Ones(1, 4), once.data(), nullptr);
  Vector twice = once;
  net.backward(params.data(), tape, Matrix::Ones(1, 4), twice.data(), nullptr);
  EXPECT_LT((twice - 2 * once).norm(), 1e-12);
}

TEST(Mlp, ParameterLayoutIsThePolicyGenotypeLayout) {
  // A policy genotype run through MlpPolicy and through nn::Mlp gives the same actions.
  const std::vector<int> hidden = {6, 5};
  MlpPolicy policy(4, 3, hidden);
  const nn::Mlp<float> net({4, 6, 5, 3}, nn::Output::kTanh);
  ASSERT_EQ(policy.parameter_count(), net.parameter_count());
  Eigen::VectorXf genes = random_vector(net.parameter_count(), 5).cast<float>();
  ASSERT_TRUE(policy.load(genes.data()));
  const Eigen::MatrixXf obs = random_matrix(4, 3, 6).cast<float>();
  nn::Mlp<float>::Tape tape;
  net.forward(genes.data(), obs, tape);
  for (int j = 0; j < 3; ++j) {
    float actions[3];
    policy.forward(obs.col(j).data(), actions);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(actions[k], tape.output()(k, j), 1e-6f);
  }
}

TEST(MlpPolicy, TheTanhGaussianHeadActsOnLocAndExploresWithItsOwnScale) {
  // SAC's network (2 * actions, linear) as the task's policy: tanh(loc) evaluated, and
  // tanh(loc + sigma * (softplus(raw) + 0.001) * eps) when exploring.
  MlpPolicy policy(4, 3, {6, 5}, PolicyHead::kTanhGaussian);
  const nn::Mlp<float> net({4, 6, 5, 6}, nn::Output::kLinear);
  ASSERT_EQ(policy.parameter_count(), net.parameter_count());
  Eigen::VectorXf genes = random_vector(net.parameter_count(), 8).cast<float>();
  ASSERT_TRUE(policy.load(genes.data()));
  const Eigen::MatrixXf obs = random_matrix(4, 1, 9).cast<float>();
  nn::Mlp<float>::Tape tape;
  net.forward(genes.data(), obs, tape);
  const Eigen::VectorXf z = tape.output().col(0);
  float actions[3], explored[3];
  const float eps[3] = {0.5f, -1.0f, 2.0f};
  policy.forward(obs.data(), actions);
  policy.explore(obs.data(), eps, 0.7f, explored);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(actions[k], std::tanh(z[k]), 1e-6f);
    const float scale = std::log1p(std::exp(z[3 + k])) + 1e-3f;
    EXPECT_NEAR(explored[k], std::tanh(z[k] + 0.7f * scale * eps[k]), 1e-5f);
  }
  // The deterministic head explores with TD3's clipped Gaussian noise.
  MlpPolicy td3(4, 3, {6, 5});
  Eigen::VectorXf td3_genes = random_vector(td3.parameter_count(), 10).cast<float>();
  ASSERT_TRUE(td3.load(td3_genes.data()));
  td3.forward(obs.data(), actions);
  td3.explore(obs.data(), eps, 0.7f, explored);
  for (int k = 0; k < 3; ++k)
    EXPECT_FLOAT_EQ(explored[k], std::max(-1.0f, std::min(1.0f, actions[k] + 0.7f * eps[k])));
}

TEST(Mlp, InitialisationIsLeCunUniformWithZeroBiases) {
  const Net net({16, 4, 1}, nn::Output::kLinear);
  Vector p(net.parameter_count());
  Rng rng(3);
  net.initialise(p.data(), [&] { return rng.uniform(); });
  EXPECT_LE(net.weights(p.data(), 0).cwiseAbs().maxCoeff(), std::sqrt(3.0 / 16));
  EXPECT_LE(net.weights(p.data(), 1).cwiseAbs().maxCoeff(), std::sqrt(3.0 / 4));
  EXPECT_EQ(net.biases(p.data(), 0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(net.biases(p.data(), 1).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Mlp, RejectsEmptyLayers) {
  EXPECT_THROW(Net({3}, nn::Output::kLinear), std::invalid_argument);
  EXPECT_THROW(Net({3, 0, 1}, nn::Output::kLinear), std::invalid_argument);
}

TEST(Td3Losses, TwinCriticLossGradientMatchesFiniteDifferences) {
  const Net critic({5, 7, 6, 1}, nn::Output::kLinear);
  const int batch = 9;
  const Vector p1 = random_vector(critic.parameter_count(), 21, 0.7);
  const Vector p2 = random_vector(critic.parameter_count(), 22, 0.7);
  const Matrix inputs = random_matrix(5, batch, 23);
  const Vector targets = random_vector(batch, 24, 2.0);
  Vector g1 = Vector::Zero(p1.size()), g2 = Vector::Zero(p2.size());
  const double loss = twin_critic_loss(critic, p1.data(), p2.data(), inputs, targets, g1.data(), g2.data());
  // The loss itself: sum over critics of the mean squared error.
  Net::Tape tape;
  double expected = 0;
  for (const Vector* p : {&p1, &p2}) {
    critic.forward(p->data(), inputs, tape);
    expected += (tape.output().transpose() - targets).squaredNorm() / batch;
  }
  EXPECT_NEAR(loss, expected, 1e-12);
  auto of1 = [&](const Vector& p) {
    return twin_critic_loss(critic, p.data(), p2.data(), inputs, targets, static_cast<double*>(nullptr), static_cast<double*>(nullptr));
  };
  auto of2 = [&](const Vector& p) {
    return twin_critic_loss(critic, p1.data(), p.data(), inputs, targets, static_cast<double*>(nullptr), static_cast<double*>(nullptr));
  };
  EXPECT_LT(relative_error(g1, numeric_gradient(of1, p1)), 1e-6);
  EXPECT_LT(relative_error(g2, numeric_gradient(of2, p2)), 1e-6);
}

TEST(Td3Losses, PolicyLossGradientMatchesFiniteDifferences) {
  const int obs_dim = 4, action_dim = 2, batch = 8;
  const Net policy({obs_dim, 6, 5, action_dim}, nn::Output::kTanh);
  const Net critic({obs_dim + action_dim, 7, 7, 1}, nn::Output::kLinear);
  const Vector pp = random_vector(policy.parameter_count(), 31, 0.8);
  const Vector cp = random_vector(critic.parameter_count(), 32, 0.8);
  const Matrix obs = random_matrix(obs_dim, batch, 33, 1.5);
  Vector g = Vector::Zero(pp.size());
  const double loss = policy_loss(policy, critic, pp.data(), cp.data(), obs, g.data());
  // -mean Q(s, pi(s)), computed directly.
  Net::Tape tape;
  policy.forward(pp.data(), obs, tape);
  Matrix in(obs_dim + action_dim, batch);
  in << obs, tape.output();
  Net::Tape q;
  critic.forward(cp.data(), in, q);
  EXPECT_NEAR(loss, -q.output().mean(), 1e-12);
  auto of = [&](const Vector& p) { return policy_loss(policy, critic, p.data(), cp.data(), obs, static_cast<double*>(nullptr)); };
  EXPECT_LT(relative_error(g, numeric_gradient(of, pp)), 1e-6);
}

TEST(Adam, StepsMatchHandComputedValues) {
  // Two parameters, lr 0.1, gradients (1, -2) then (0.5, 4):
  // t = 1: m = (0.1, -0.2), v = (0.001, 0.004), m^ = g, v^ = g^2, step = lr * sign(g).
  // t = 2: m = (0.14, 0.22), v = (0.0012490, 0.0199960);
  //        m^ = m / 0.19, v^ = v / 0.001999, step = lr * m^ / (sqrt(v^) + 1e-8).
  nn::Adam<double> adam(2, 0.1);
  double p[2] = {1.0, 1.0};
  const double g1[2] = {1.0, -2.0};
  adam.step(p, g1);
  const double p0 = 1.0 - 0.1 * 1.0 / (1.0 + 1e-8), p1 = 1.0 + 0.1 * 2.0 / (2.0 + 1e-8);
  EXPECT_NEAR(p[0], p0, 1e-12);
  EXPECT_NEAR(p[1], p1, 1e-12);
  const double g2[2] = {0.5, 4.0};
  adam.step(p, g2);
  const double m0 = 0.9 * 0.1 + 0.1 * 0.5, m1 = 0.9 * -0.2 + 0.1 * 4.0;
  const double v0 = 0.999 * 0.001 + 0.001 * 0.25, v1 = 0.999 * 0.004 + 0.001 * 16.0;
  const double c1 = 1 - 0.9 * 0.9, c2 = 1 - 0.999 * 0.999;
  EXPECT_NEAR(p[0], p0 - 0.1 * (m0 / c1) / (std::sqrt(v0 / c2) + 1e-8), 1e-12);
  EXPECT_NEAR(p[1], p1 - 0.1 * (m1 / c1) / (std::sqrt(v1 / c2) + 1e-8), 1e-12);
  EXPECT_EQ(adam.steps(), 2);
}

}  // namespace
}  // namespace qdfleet
