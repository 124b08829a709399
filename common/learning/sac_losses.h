// The losses of SAC (Haarnoja et al. 2018, with the automatic temperature of its second
// version) with their gradients, on nn::Mlp networks, as QDax's SAC computes them.
//
// The policy is a tanh-Gaussian: the network maps obs to 2 * action_dim linear outputs,
// loc (rows [0, A)) and a raw scale (rows [A, 2A)); scale = softplus(raw) + kMinScale,
// u = loc + scale * eps with eps ~ N(0, 1) (reparameterised), action = tanh(u), and
//   log pi(action | obs) = sum_j [ -eps_j^2 / 2 - log scale_j - log(2 pi) / 2
//                                  - 2 (log 2 - u_j - softplus(-2 u_j)) ],
// the last term being log(1 - tanh(u_j)^2) written stably. Its deterministic action is
// tanh(loc). Templated on the scalar so the gradient checks run in double.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "common/learning/mlp.h"

namespace qdfleet {

constexpr double kSacMinScale = 1e-3;

template <class T>
T softplus(T x) {
  return x > T(0) ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
}
template <class T>
T sigmoid(T x) {
  return x >= T(0) ? T(1) / (T(1) + std::exp(-x)) : std::exp(x) / (T(1) + std::exp(x));
}

// Actions drawn from a tanh-Gaussian policy's outputs, with what their gradients need.
template <class T>
struct TanhGaussianDraw {
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  Matrix actions;                          // A x n, tanh(u)
  Matrix pre_tanh;                         // u
  Matrix scale;                            // softplus(raw) + kSacMinScale
  Matrix eps;                              // the noise drawn
  Eigen::Matrix<T, 1, Eigen::Dynamic> log_prob;  // 1 x n
};

// outputs: 2A x n policy outputs; eps: A x n standard normal draws.
template <class T>
TanhGaussianDraw<T> tanh_gaussian_draw(const typename TanhGaussianDraw<T>::Matrix& outputs,
                                       const typename TanhGaussianDraw<T>::Matrix& eps) {
  const int a = static_cast<int>(eps.rows());
  TanhGaussianDraw<T> d;
  d.eps = eps;
  d.scale = outputs.bottomRows(a).unaryExpr([](T r) { return softplus(r) + T(kSacMinScale); });
  d.pre_tanh = outputs.topRows(a) + d.scale.cwiseProduct(eps);
  d.actions = d.pre_tanh.array().tanh().matrix();
  const T half_log_2pi = T(0.5) * std::log(T(2) * T(M_PI));
  d.log_prob.resize(eps.cols());
  for (int b = 0; b < eps.cols(); ++b) {
    T lp = 0;
    for (int j = 0; j < a; ++j) {
      const T u = d.pre_tanh(j, b);
      lp += -T(0.5) * eps(j, b) * eps(j, b) - std::log(d.scale(j, b)) - half_log_2pi -
            T(2) * (std::log(T(2)) - u - softplus(-T(2) * u));
    }
    d.log_prob(b) = lp;
  }
  return d;
}

// The gradient with respect to the policy outputs (2A x n) of
//   sum_b [ dL/d action_b . action_b + w_b * log pi_b ]
// given dL/d(actions) (A x n) and the weights w (1 x n) of the log-probabilities.
template <class T>
typename TanhGaussianDraw<T>::Matrix tanh_gaussian_backward(const TanhGaussianDraw<T>& d,
                                                            const typename TanhGaussianDraw<T>::Matrix& outputs,
                                                            const typename TanhGaussianDraw<T>::Matrix& d_actions,
                                                            const Eigen::Matrix<T, 1, Eigen::Dynamic>& w) {
  const int a = static_cast<int>(d.eps.rows());
  typename TanhGaussianDraw<T>::Matrix d_out(2 * a, d.eps.cols());
  for (int b = 0; b < d.eps.cols(); ++b)
    for (int j = 0; j < a; ++j) {
      const T act = d.actions(j, b);
      // d log pi / du = 2 tanh(u) (from -log(1 - tanh^2 u)); d log pi / d scale = -1 / scale.
      const T du = d_actions(j, b) * (T(1) - act * act) + w(b) * T(2) * act;
      const T dscale = du * d.eps(j, b) - w(b) / d.scale(j, b);
      d_out(j, b) = du;
      d_out(a + j, b) = dscale * sigmoid(outputs(a + j, b));
    }
  return d_out;
}

// The actor loss L = mean_b [ alpha * log pi(a_b | s_b) - min(Q1, Q2)(s_b, a_b) ], a_b the
// reparameterised draw of eps's column b; the critics are held fixed. Adds dL/d(policy) to
// grad (may be null). When `log_prob` is given it receives the draws' log-probabilities
// (the temperature's loss uses them).
template <class T>
T sac_actor_loss(const nn::Mlp<T>& policy, const nn::Mlp<T>& critic, const T* policy_params,
                 const T* critic1, const T* critic2, const typename nn::Mlp<T>::Matrix& obs,
                 const typename nn::Mlp<T>::Matrix& eps, T alpha, T* grad,
                 Eigen::Matrix<T, 1, Eigen::Dynamic>* log_prob = nullptr) {
  using Matrix = typename nn::Mlp<T>::Matrix;
  const int obs_dim = static_cast<int>(obs.rows()), a = static_cast<int>(eps.rows());
  const int n = static_cast<int>(obs.cols());
  typename nn::Mlp<T>::Tape policy_tape, tape1, tape2;
  policy.forward(policy_params, obs, policy_tape);
  const TanhGaussianDraw<T> d = tanh_gaussian_draw<T>(policy_tape.output(), eps);
  if (log_prob != nullptr) *log_prob = d.log_prob;
  Matrix inputs(obs_dim + a, n);
  inputs.topRows(obs_dim) = obs;
  inputs.bottomRows(a) = d.actions;
  critic.forward(critic1, inputs, tape1);
  critic.forward(critic2, inputs, tape2);
  T loss = 0;
  Matrix dq1 = Matrix::Zero(1, n), dq2 = Matrix::Zero(1, n);
  for (int b = 0; b < n; ++b) {
    const T q1 = tape1.output()(0, b), q2 = tape2.output()(0, b);
    loss += alpha * d.log_prob(b) - std::min(q1, q2);
    (q1 <= q2 ? dq1 : dq2)(0, b) = -T(1) / T(n);  // the gradient of a min goes to its argument
  }
  loss /= T(n);
  if (grad != nullptr) {
    Matrix d_in1, d_in2;
    critic.backward(critic1, tape1, dq1, nullptr, &d_in1);
    critic.backward(critic2, tape2, dq2, nullptr, &d_in2);
    const Matrix d_actions = d_in1.bottomRows(a) + d_in2.bottomRows(a);
    const Eigen::Matrix<T, 1, Eigen::Dynamic> w = Eigen::Matrix<T, 1, Eigen::Dynamic>::Constant(n, alpha / T(n));
    policy.backward(policy_params, policy_tape, tanh_gaussian_backward(d, policy_tape.output(), d_actions, w),
                    grad, nullptr);
  }
  return loss;
}

// The critics' regression targets y = reward_scaling * r + (1 - done) * discount *
// (min(Q1', Q2') - alpha * log pi(a' | s')), from the target critics' values at (s', a').
template <class T>
Eigen::Matrix<T, Eigen::Dynamic, 1> sac_critic_targets(const Eigen::Matrix<T, Eigen::Dynamic, 1>& rewards,
                                                       const Eigen::Matrix<T, Eigen::Dynamic, 1>& dones,
                                                       const Eigen::Matrix<T, 1, Eigen::Dynamic>& next_q1,
                                                       const Eigen::Matrix<T, 1, Eigen::Dynamic>& next_q2,
                                                       const Eigen::Matrix<T, 1, Eigen::Dynamic>& next_log_prob,
                                                       T alpha, T discount, T reward_scaling) {
  const Eigen::Matrix<T, 1, Eigen::Dynamic> next_v = next_q1.cwiseMin(next_q2) - alpha * next_log_prob;
  return (reward_scaling * rewards.array() + (T(1) - dones.array()) * discount * next_v.transpose().array()).matrix();
}

// The temperature's loss L = alpha * mean_b (-log pi_b - target_entropy), alpha =
// exp(log_alpha), the log-probabilities held fixed; returns it and writes dL/d(log_alpha).
template <class T>
T sac_temperature_loss(T log_alpha, const Eigen::Matrix<T, 1, Eigen::Dynamic>& log_prob, T target_entropy,
                       T* grad) {
  const T alpha = std::exp(log_alpha);
  const T loss = alpha * (-log_prob.array() - target_entropy).mean();
  if (grad != nullptr) *grad = loss;  // d(alpha * c) / d log_alpha = alpha * c
  return loss;
}

}  // namespace qdfleet
