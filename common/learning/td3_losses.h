// The two losses of TD3 (Fujimoto et al. 2018) with their gradients, on nn::Mlp networks.
// A critic maps [obs; action] (obs_dim + action_dim rows) to one value; a policy maps obs to
// actions in [-1, 1]. Templated on the scalar so the gradient checks run in double.
#pragma once

#include <Eigen/Core>

#include "common/learning/mlp.h"

namespace qdfleet {

// Critic regression to fixed targets, summed over the twin critics as QDax does:
//   L = sum_c mean_b (Q_c(s_b, a_b) - y_b)^2.
// inputs: [obs; action] per column. Adds dL/d(params_c) to grad_c (either may be null).
template <class T>
T twin_critic_loss(const nn::Mlp<T>& critic, const T* params1, const T* params2,
                   const typename nn::Mlp<T>::Matrix& inputs,
                   const Eigen::Matrix<T, Eigen::Dynamic, 1>& targets, T* grad1, T* grad2) {
  using Matrix = typename nn::Mlp<T>::Matrix;
  const T n = static_cast<T>(inputs.cols());
  typename nn::Mlp<T>::Tape tape;
  T loss = 0;
  const T* params[2] = {params1, params2};
  T* grads[2] = {grad1, grad2};
  for (int c = 0; c < 2; ++c) {
    critic.forward(params[c], inputs, tape);
    const Matrix error = tape.output() - targets.transpose();
    loss += error.squaredNorm() / n;
    if (grads[c] != nullptr) critic.backward(params[c], tape, (T(2) / n) * error, grads[c], nullptr);
  }
  return loss;
}

// The deterministic policy gradient loss L = -mean_b Q(s_b, pi(s_b)) against one critic;
// adds dL/d(policy_params) to grad. The critic is held fixed.
template <class T>
T policy_loss(const nn::Mlp<T>& policy, const nn::Mlp<T>& critic, const T* policy_params,
              const T* critic_params, const typename nn::Mlp<T>::Matrix& obs, T* grad) {
  using Matrix = typename nn::Mlp<T>::Matrix;
  const int obs_dim = static_cast<int>(obs.rows());
  const T n = static_cast<T>(obs.cols());
  typename nn::Mlp<T>::Tape policy_tape, critic_tape;
  policy.forward(policy_params, obs, policy_tape);
  Matrix inputs(obs_dim + policy.output_dim(), obs.cols());
  inputs.topRows(obs_dim) = obs;
  inputs.bottomRows(policy.output_dim()) = policy_tape.output();
  critic.forward(critic_params, inputs, critic_tape);
  const T loss = -critic_tape.output().sum() / n;
  if (grad != nullptr) {
    Matrix d_inputs;
    critic.backward(critic_params, critic_tape, Matrix::Constant(1, obs.cols(), -T(1) / n), nullptr,
                    &d_inputs);
    policy.backward(policy_params, policy_tape, d_inputs.bottomRows(policy.output_dim()), grad, nullptr);
  }
  return loss;
}

}  // namespace qdfleet
