// Adam (Kingma & Ba 2015) on a flat parameter vector, with optax's defaults and arithmetic:
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,
//   p -= lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace qdfleet {
namespace nn {

template <class T>
class Adam {
 public:
  using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;

  Adam() = default;
  Adam(int parameter_count, T learning_rate) : learning_rate_(learning_rate) {
    m_.setZero(parameter_count);
    v_.setZero(parameter_count);
  }

  // One step of params (parameter_count values) down the gradient grad.
  void step(T* params, const T* grad) {
    ++t_;
    const T c1 = T(1) - std::pow(kBeta1, static_cast<T>(t_));
    const T c2 = T(1) - std::pow(kBeta2, static_cast<T>(t_));
    const Eigen::Map<const Vector> g(grad, m_.size());
    Eigen::Map<Vector> p(params, m_.size());
    m_ = kBeta1 * m_ + (T(1) - kBeta1) * g;
    v_ = kBeta2 * v_ + (T(1) - kBeta2) * g.cwiseAbs2();
    p.array() -= learning_rate_ * (m_.array() / c1) / ((v_.array() / c2).sqrt() + kEpsilon);
  }

  T learning_rate() const { return learning_rate_; }
  int64_t steps() const { return t_; }
  const Vector& first_moment() const { return m_; }
  const Vector& second_moment() const { return v_; }
  // Restores a saved state (checkpoints).
  void restore(int64_t steps, Vector m, Vector v) {
    t_ = steps;
    m_ = std::move(m);
    v_ = std::move(v);
  }

  static constexpr T kBeta1 = T(0.9);
  static constexpr T kBeta2 = T(0.999);
  static constexpr T kEpsilon = T(1e-8);

 private:
  T learning_rate_ = T(0);
  int64_t t_ = 0;
  Vector m_, v_;
};

}  // namespace nn
}  // namespace qdfleet
