// OpenAI-ES (Salimans et al. 2017) as the MEMES paper uses it: mirrored (antithetic)
// Gaussian samples around a mean, centred rank normalisation of the scores, the gradient
//   g = 1 / (N sigma) * sum_i r_i eps_i
// and an Adam step (ascent), with an optional L2 coefficient.
//
// Noise is never stored: pair p of step t uses eps = fill_normal(noise_key(t, p)), so the
// master can regenerate it for the gradient, and a worker can rebuild a sample from
// (mean, noise key, sign) bit for bit.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace qdfleet {

struct EsParameters {
  int population = 512;  // samples per step, even (mirrored pairs)
  float sigma = 0.02f;
  float learning_rate = 0.01f;
  float l2_coefficient = 0.0f;
  float adam_beta1 = 0.9f;
  float adam_beta2 = 0.999f;
  float adam_epsilon = 1e-8f;
};

// Ranks of `scores` mapped linearly onto [-0.5, 0.5] (ties broken by index, so the result
// is deterministic). A single score maps to 0.
Eigen::VectorXf centered_ranks(const Eigen::VectorXf& scores);

class EsOptimizer {
 public:
  // Throws std::invalid_argument on an odd or non-positive population, sigma <= 0 or
  // learning_rate <= 0.
  EsOptimizer(Eigen::VectorXf mean, EsParameters parameters, uint64_t key);

  int population() const { return p_.population; }
  int dim() const { return static_cast<int>(mean_.size()); }
  const Eigen::VectorXf& mean() const { return mean_; }
  const EsParameters& parameters() const { return p_; }
  uint64_t steps() const { return t_; }

  // Key of the noise shared by samples 2p (+eps) and 2p+1 (-eps) of step `step`.
  uint64_t noise_key(uint64_t step, int pair) const;
  // Sample i of step `step` is perturb(mean, noise_key(step, i / 2), sample_scale(i)), i.e.
  // mean + sigma * eps for even i and mean - sigma * eps for odd i. dim x 1.
  float sample_scale(int i) const;
  Eigen::VectorXf sample(uint64_t step, int i) const;
  // Moves the mean (e.g. projecting it into the genotype box) without touching Adam's state.
  void set_mean(Eigen::VectorXf mean);
  // All samples of step `step`, dim x population.
  Eigen::MatrixXf samples(uint64_t step) const;

  // One Adam ascent step from the scores of samples(step) (higher is better). Throws
  // std::invalid_argument when scores has the wrong size or a non-finite entry.
  void update(uint64_t step, const Eigen::VectorXf& scores);

  // Starts again from `mean` with a fresh optimiser state (MEMES restarts).
  void restart(Eigen::VectorXf mean);

  // Mean and Adam state (m, v, t), for checkpoints. load() throws ConfigError on a state
  // of another dimension.
  std::string save() const;
  void load(const std::string& state);

 private:
  Eigen::VectorXf mean_;
  EsParameters p_;
  uint64_t key_;
  Eigen::VectorXf m_, v_;
  uint64_t t_ = 0;
};

}  // namespace qdfleet
