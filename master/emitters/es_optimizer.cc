#include "master/emitters/es_optimizer.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "common/config_error.h"
#include "common/variation/es_noise.h"
#include "common/rng.h"
#include "proto/emitters/es_state.pb.h"

namespace qdfleet {

Eigen::VectorXf centered_ranks(const Eigen::VectorXf& scores) {
  const int n = static_cast<int>(scores.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[a] < scores[b]; });
  Eigen::VectorXf r(n);
  for (int rank = 0; rank < n; ++rank)
    r[order[rank]] = n > 1 ? static_cast<float>(rank) / static_cast<float>(n - 1) - 0.5f : 0.0f;
  return r;
}

EsOptimizer::EsOptimizer(Eigen::VectorXf mean, EsParameters parameters, uint64_t key)
    : mean_(std::move(mean)), p_(parameters), key_(key) {
  if (p_.population < 2 || p_.population % 2 != 0)
    throw std::invalid_argument("ES population must be even and >= 2, got " +
                                std::to_string(p_.population));
  if (!(p_.sigma > 0) || !(p_.learning_rate > 0))
    throw std::invalid_argument("ES sigma and learning rate must be > 0");
  m_ = Eigen::VectorXf::Zero(mean_.size());
  v_ = Eigen::VectorXf::Zero(mean_.size());
}

uint64_t EsOptimizer::noise_key(uint64_t step, int pair) const {
  return derive_key(key_, step, static_cast<uint64_t>(pair));
}

float EsOptimizer::sample_scale(int i) const { return (i % 2 == 0) ? p_.sigma : -p_.sigma; }

Eigen::VectorXf EsOptimizer::sample(uint64_t step, int i) const {
  Eigen::VectorXf x(mean_.size());
  perturb(mean_.data(), static_cast<size_t>(mean_.size()), noise_key(step, i / 2), sample_scale(i),
          x.data());
  return x;
}

Eigen::MatrixXf EsOptimizer::samples(uint64_t step) const {
  Eigen::MatrixXf out(mean_.size(), p_.population);
  for (int i = 0; i < p_.population; ++i) out.col(i) = sample(step, i);
  return out;
}

void EsOptimizer::update(uint64_t step, const Eigen::VectorXf& scores) {
  if (scores.size() != p_.population)
    throw std::invalid_argument("ES update: expected " + std::to_string(p_.population) + " scores");
  if (!scores.allFinite()) throw std::invalid_argument("ES update: non-finite score");
  const Eigen::VectorXf r = centered_ranks(scores);
  // Mirrored pairs: r+ eps - r- eps; the noise is regenerated, never stored.
  Eigen::VectorXf g = Eigen::VectorXf::Zero(mean_.size());
  Eigen::VectorXf eps(mean_.size());
  for (int pair = 0; pair < p_.population / 2; ++pair) {
    fill_normal(noise_key(step, pair), 0, eps.data(), static_cast<size_t>(eps.size()));
    g += (r[2 * pair] - r[2 * pair + 1]) * eps;
  }
  g /= static_cast<float>(p_.population) * p_.sigma;
  // Adam minimises: the loss gradient is -g plus the L2 term.
  const Eigen::VectorXf loss_grad = -g + p_.l2_coefficient * mean_;
  ++t_;
  m_ = p_.adam_beta1 * m_ + (1 - p_.adam_beta1) * loss_grad;
  v_ = p_.adam_beta2 * v_ + (1 - p_.adam_beta2) * loss_grad.cwiseProduct(loss_grad);
  const float t = static_cast<float>(t_);
  const float a = p_.learning_rate * std::sqrt(1 - std::pow(p_.adam_beta2, t)) /
                  (1 - std::pow(p_.adam_beta1, t));
  mean_ -= a * (m_.array() / (v_.array().sqrt() + p_.adam_epsilon)).matrix();
}

void EsOptimizer::set_mean(Eigen::VectorXf mean) {
  if (mean.size() != mean_.size()) throw std::invalid_argument("ES set_mean: wrong dimension");
  mean_ = std::move(mean);
}

void EsOptimizer::restart(Eigen::VectorXf mean) {
  if (mean.size() != mean_.size()) throw std::invalid_argument("ES restart: wrong dimension");
  mean_ = std::move(mean);
  m_.setZero();
  v_.setZero();
  t_ = 0;
}

std::string EsOptimizer::save() const {
  checkpoint::EsState s;
  s.mutable_mean()->Add(mean_.data(), mean_.data() + mean_.size());
  s.mutable_adam_m()->Add(m_.data(), m_.data() + m_.size());
  s.mutable_adam_v()->Add(v_.data(), v_.data() + v_.size());
  s.set_adam_t(t_);
  std::string out;
  s.SerializeToString(&out);
  return out;
}

void EsOptimizer::load(const std::string& state) {
  checkpoint::EsState s;
  const int n = static_cast<int>(mean_.size());
  if (!s.ParseFromString(state) || s.mean_size() != n || s.adam_m_size() != n ||
      s.adam_v_size() != n)
    throw ConfigError("checkpoint: ES state does not match the genotype dimension");
  mean_ = Eigen::Map<const Eigen::VectorXf>(s.mean().data(), n);
  m_ = Eigen::Map<const Eigen::VectorXf>(s.adam_m().data(), n);
  v_ = Eigen::Map<const Eigen::VectorXf>(s.adam_v().data(), n);
  t_ = s.adam_t();
}

}  // namespace qdfleet
