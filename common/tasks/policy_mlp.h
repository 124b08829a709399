// The policy network of the physics tasks (Lim et al. 2022, MEMES): a multilayer perceptron
// obs -> 64 -> 64 -> actions, tanh after every layer, so actions lie in [-1, 1].
//
// Genotype layout (flat float vector, layer by layer, input layer first): for a layer with
// fan_in n and fan_out m, first the m*n weights row by row (the weight from input j to
// output i at offset i*n + j), then the m biases. The genotype holds the parameters in
// units of their initialisation scale:
//   weight = gene * sqrt(6 / (n + m))   (Glorot/Xavier uniform limit)
//   bias   = gene * 1 / sqrt(n)         (LeCun uniform limit)
// so genes drawn uniformly in [-1, 1] (the master's initial population for genotype bounds
// [-1, 1]) are exactly Xavier-uniform weights and LeCun-uniform biases, and one mutation
// step size fits every layer.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace qdfleet {

class MlpPolicy {
 public:
  // hidden: the hidden layer widths (Lim et al. 2022 and MEMES: {64, 64}).
  MlpPolicy(int obs_dim, int action_dim, std::vector<int> hidden = {64, 64});

  int obs_dim() const { return sizes_.front(); }
  int action_dim() const { return sizes_.back(); }
  // Number of genes (= network parameters).
  int parameter_count() const { return parameter_count_; }

  // Loads the network from a genotype of parameter_count() genes (layout above). Returns
  // false, and leaves the network unusable, if a gene is not finite.
  bool load(const float* genotype);
  // actions[action_dim] = network(obs[obs_dim]). Non-finite observations give non-finite
  // actions; callers check.
  void forward(const float* obs, float* actions);

 private:
  std::vector<int> sizes_;  // obs, hidden..., actions
  int parameter_count_ = 0;
  std::vector<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> weights_;
  std::vector<Eigen::VectorXf> biases_;
  std::vector<Eigen::VectorXf> activations_;  // scratch per layer
};

}  // namespace qdfleet
