// A multilayer perceptron with a hand-written backward pass, for the learners (critics,
// policies and their policy gradients). Hidden layers use ReLU; the output is linear (a
// critic) or tanh (a policy, as MlpPolicy in common/tasks/policy_mlp.h).
//
// The network holds no parameters: they are one flat vector in MlpPolicy's genotype layout
// (per layer, input layer first: the out x in weights row by row, then the out biases), so a
// policy genotype is its parameter vector and gradients are vectors of the same layout.
// A batch is a matrix with one sample per column. Templated on the scalar: float for the
// learners, double for the gradient checks.
//
// Determinism: every product is a plain Eigen product on one thread and every reduction
// runs in a fixed order, so a result depends only on the inputs and the instruction set
// the program was built for, never on thread counts or timing.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace qdfleet {
namespace nn {

enum class Output { kLinear, kTanh };

template <class T>
class Mlp {
 public:
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
  using RowMajor = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // sizes: input, hidden..., output. Throws std::invalid_argument on fewer than two sizes or
  // a size below 1.
  Mlp(std::vector<int> sizes, Output output) : sizes_(std::move(sizes)), output_(output) {
    if (sizes_.size() < 2) throw std::invalid_argument("an MLP needs an input and an output size");
    for (int s : sizes_)
      if (s < 1) throw std::invalid_argument("MLP layer of size " + std::to_string(s));
    for (size_t l = 0; l + 1 < sizes_.size(); ++l) {
      offsets_.push_back(parameter_count_);
      parameter_count_ += sizes_[l + 1] * (sizes_[l] + 1);
    }
  }

  int input_dim() const { return sizes_.front(); }
  int output_dim() const { return sizes_.back(); }
  int layers() const { return static_cast<int>(offsets_.size()); }
  int parameter_count() const { return parameter_count_; }
  const std::vector<int>& sizes() const { return sizes_; }
  Output output() const { return output_; }

  // What a forward pass keeps for its backward pass.
  struct Tape {
    std::vector<Matrix> activations;  // layer inputs: activations[0] = x, ..., then the output
    std::vector<Matrix> pre;          // pre-activations of each layer
    const Matrix& output() const { return activations.back(); }
  };

  // Forward pass of x (input_dim x batch) under `params`; the result is tape.output().
  void forward(const T* params, const Matrix& x, Tape& tape) const {
    tape.activations.resize(offsets_.size() + 1);
    tape.pre.resize(offsets_.size());
    tape.activations[0] = x;
    for (int l = 0; l < layers(); ++l) {
      Matrix& z = tape.pre[l];
      z.noalias() = weights(params, l) * tape.activations[l];
      z.colwise() += biases(params, l);
      Matrix& a = tape.activations[l + 1];
      if (l + 1 < layers()) a = z.cwiseMax(T(0));
      else if (output_ == Output::kTanh) a = z.array().tanh().matrix();
      else a = z;
    }
  }

  // Backward pass of the forward pass in `tape`, given dL/d(output) (output_dim x batch):
  // adds dL/d(params) to grad (parameter_count values) and, when dx is given, writes
  // dL/dx (input_dim x batch) to it. grad may be null when only dx is wanted.
  void backward(const T* params, const Tape& tape, const Matrix& dy, T* grad, Matrix* dx) const {
    Matrix delta = dy;  // dL/dz of the current layer
    for (int l = layers() - 1; l >= 0; --l) {
      if (l + 1 < layers())
        delta = (tape.pre[l].array() > T(0)).select(delta, T(0));
      else if (output_ == Output::kTanh)
        delta.array() *= T(1) - tape.activations[l + 1].array().square();
      if (grad != nullptr) {
        mutable_weights(grad, l).noalias() += delta * tape.activations[l].transpose();
        mutable_biases(grad, l) += delta.rowwise().sum();
      }
      if (l > 0) {
        Matrix below;
        below.noalias() = weights(params, l).transpose() * delta;
        delta.swap(below);
      } else if (dx != nullptr) {
        dx->noalias() = weights(params, l).transpose() * delta;
      }
    }
  }

  // The weights (out x in) and biases of layer l within a parameter vector.
  Eigen::Map<const RowMajor> weights(const T* params, int l) const {
    return Eigen::Map<const RowMajor>(params + offsets_[l], sizes_[l + 1], sizes_[l]);
  }
  Eigen::Map<const Vector> biases(const T* params, int l) const {
    return Eigen::Map<const Vector>(params + offsets_[l] + sizes_[l + 1] * sizes_[l], sizes_[l + 1]);
  }
  Eigen::Map<RowMajor> mutable_weights(T* params, int l) const {
    return Eigen::Map<RowMajor>(params + offsets_[l], sizes_[l + 1], sizes_[l]);
  }
  Eigen::Map<Vector> mutable_biases(T* params, int l) const {
    return Eigen::Map<Vector>(params + offsets_[l] + sizes_[l + 1] * sizes_[l], sizes_[l + 1]);
  }

  // Fills `params` as the reference initialises a dense layer: weights LeCun-uniform,
  // U(-sqrt(3 / fan_in), sqrt(3 / fan_in)), biases 0; `uniform01` returns U[0, 1) draws.
  template <class Uniform01>
  void initialise(T* params, Uniform01&& uniform01) const {
    for (int l = 0; l < layers(); ++l) {
      const T limit = std::sqrt(T(3) / T(sizes_[l]));
      auto w = mutable_weights(params, l);
      for (int i = 0; i < w.rows(); ++i)
        for (int j = 0; j < w.cols(); ++j) w(i, j) = limit * (T(2) * T(uniform01()) - T(1));
      mutable_biases(params, l).setZero();
    }
  }

 private:
  std::vector<int> sizes_;
  Output output_;
  std::vector<int> offsets_;
  int parameter_count_ = 0;
};

}  // namespace nn
}  // namespace qdfleet
