// The policy network of the physics tasks, as QDax's MLP (Lim et al. 2022, MEMES, PBT-ME):
// obs -> hidden... -> actions, ReLU after every hidden layer and tanh after the last, so
// actions lie in [-1, 1]. Hidden sizes are a task option: 64-64 (Lim et al., MEMES),
// 256-256 (PBT-ME).
//
// The genotype is the raw parameter vector, layer by layer, input layer first: for a layer
// with fan_in n and fan_out m, first the m*n weights row by row (the weight from input j to
// output i at offset i*n + j), then the m biases. The initial population is drawn as the
// reference initialises its networks: weights LeCun-uniform, U(-sqrt(3/n), sqrt(3/n)), and
// biases 0 (init_box()).
//
// With the tanh-Gaussian head (SAC's policy) the last layer has 2 * action_dim outputs and
// no tanh: loc (the first action_dim) and a raw scale; the action is tanh(loc), and an
// exploring action tanh(loc + sigma * (softplus(raw) + 0.001) * eps) (common/learning/sac_losses.h).
// With the deterministic head an exploring action is clip(tanh(z) + sigma * eps, -1, 1), TD3's
// exploration noise.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace qdfleet {

enum class PolicyHead { kDeterministic, kTanhGaussian };

class MlpPolicy {
 public:
  // Throws std::invalid_argument on an empty layer.
  MlpPolicy(int obs_dim, int action_dim, std::vector<int> hidden = {64, 64},
            PolicyHead head = PolicyHead::kDeterministic);

  int obs_dim() const { return sizes_.front(); }
  int action_dim() const { return action_dim_; }
  PolicyHead head() const { return head_; }
  // Number of genes (= network parameters).
  int parameter_count() const { return parameter_count_; }

  // Per gene, the interval its initial value is drawn from uniformly (layout above):
  // +-sqrt(3 / fan_in) for a weight, [0, 0] for a bias.
  void init_box(Eigen::VectorXf& lower, Eigen::VectorXf& upper) const;

  // Loads the network from a genotype of parameter_count() genes (layout above). Returns
  // false, and leaves the network unusable, if a gene is not finite.
  bool load(const float* genotype);
  // actions[action_dim] = network(obs[obs_dim]). Non-finite observations give non-finite
  // actions; callers check.
  void forward(const float* obs, float* actions);
  // An exploring action: eps holds action_dim standard normal draws, sigma scales them (above).
  void explore(const float* obs, const float* eps, float sigma, float* actions);

 private:
  // The last layer's outputs for obs, in activations_.back().
  void outputs(const float* obs);

  std::vector<int> sizes_;  // obs, hidden..., outputs
  int action_dim_;
  PolicyHead head_;
  int parameter_count_ = 0;
  std::vector<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> weights_;
  std::vector<Eigen::VectorXf> biases_;
  std::vector<Eigen::VectorXf> activations_;  // scratch per layer
};

}  // namespace qdfleet
