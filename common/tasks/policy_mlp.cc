#include "common/tasks/policy_mlp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/learning/sac_losses.h"

namespace qdfleet {

MlpPolicy::MlpPolicy(int obs_dim, int action_dim, std::vector<int> hidden, PolicyHead head)
    : action_dim_(action_dim), head_(head) {
  if (obs_dim < 1 || action_dim < 1) throw std::invalid_argument("MlpPolicy: empty layer");
  sizes_.push_back(obs_dim);
  for (int h : hidden) {
    if (h < 1) throw std::invalid_argument("MlpPolicy: empty hidden layer");
    sizes_.push_back(h);
  }
  sizes_.push_back(head == PolicyHead::kTanhGaussian ? 2 * action_dim : action_dim);
  for (size_t l = 0; l + 1 < sizes_.size(); ++l) {
    weights_.emplace_back(sizes_[l + 1], sizes_[l]);
    biases_.emplace_back(sizes_[l + 1]);
    activations_.emplace_back(sizes_[l + 1]);
    parameter_count_ += sizes_[l + 1] * sizes_[l] + sizes_[l + 1];
  }
}

void MlpPolicy::init_box(Eigen::VectorXf& lower, Eigen::VectorXf& upper) const {
  lower.resize(parameter_count_);
  upper.resize(parameter_count_);
  int k = 0;
  for (size_t l = 0; l + 1 < sizes_.size(); ++l) {
    const int n = sizes_[l], m = sizes_[l + 1];
    const float limit = std::sqrt(3.0f / static_cast<float>(n));
    lower.segment(k, m * n).setConstant(-limit);
    upper.segment(k, m * n).setConstant(limit);
    k += m * n;
    lower.segment(k, m).setZero();
    upper.segment(k, m).setZero();
    k += m;
  }
}

bool MlpPolicy::load(const float* genotype) {
  const float* p = genotype;
  bool finite = true;
  for (size_t l = 0; l < weights_.size(); ++l) {
    const int n = sizes_[l], m = sizes_[l + 1];
    weights_[l] =
        Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(p, m, n);
    p += static_cast<size_t>(m) * n;
    biases_[l] = Eigen::Map<const Eigen::VectorXf>(p, m);
    p += m;
    finite = finite && weights_[l].allFinite() && biases_[l].allFinite();
  }
  return finite;
}

void MlpPolicy::outputs(const float* obs) {
  const Eigen::Map<const Eigen::VectorXf> x(obs, sizes_.front());
  const size_t last = weights_.size() - 1;
  for (size_t l = 0; l < weights_.size(); ++l) {
    Eigen::VectorXf& out = activations_[l];
    if (l == 0)
      out.noalias() = weights_[l] * x;
    else
      out.noalias() = weights_[l] * activations_[l - 1];
    out += biases_[l];
    if (l != last) out = out.cwiseMax(0.0f);
  }
}

void MlpPolicy::forward(const float* obs, float* actions) {
  outputs(obs);
  Eigen::Map<Eigen::VectorXf>(actions, action_dim_) = activations_.back().head(action_dim_).array().tanh().matrix();
}

void MlpPolicy::explore(const float* obs, const float* eps, float sigma, float* actions) {
  outputs(obs);
  const Eigen::VectorXf& z = activations_.back();
  for (int j = 0; j < action_dim_; ++j) {
    if (head_ == PolicyHead::kDeterministic) {
      actions[j] = std::max(-1.0f, std::min(1.0f, std::tanh(z[j]) + sigma * eps[j]));
    } else {
      const float scale = softplus(z[action_dim_ + j]) + static_cast<float>(kSacMinScale);
      actions[j] = std::tanh(z[j] + sigma * scale * eps[j]);
    }
  }
}

}  // namespace qdfleet
