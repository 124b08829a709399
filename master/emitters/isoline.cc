#include "master/emitters/isoline.h"

#include <stdexcept>
#include <string>

#include "common/variation/es_noise.h"
#include "common/rng.h"

namespace qdfleet {

IsolineNoise take_isoline_noise(Rng& rng, int genotype_dim, int n) {
  IsolineNoise noise;
  noise.key = rng.key();
  noise.first = 2 * rng.counter();
  noise.dim = static_cast<uint64_t>(genotype_dim);
  noise.n = static_cast<uint64_t>(n);
  // What rng.normals() of n * dim + n values would consume.
  rng = Rng(rng.key(), rng.counter() + (noise.n * noise.dim + noise.n + 1) / 2);
  return noise;
}

Eigen::MatrixXf isoline_variation(const Eigen::MatrixXf& parents1, const Eigen::MatrixXf& parents2,
                                  float iso_sigma, float line_sigma,
                                  const Eigen::VectorXf& lower, const Eigen::VectorXf& upper,
                                  Rng& rng) {
  const Eigen::Index dim = parents1.rows();
  const Eigen::Index n = parents1.cols();
  if (parents2.rows() != dim || parents2.cols() != n) {
    throw std::invalid_argument("isoline_variation: parents1 is " + std::to_string(dim) + "x" +
                                std::to_string(n) + " but parents2 is " +
                                std::to_string(parents2.rows()) + "x" +
                                std::to_string(parents2.cols()));
  }
  if (lower.size() != dim || upper.size() != dim) {
    throw std::invalid_argument("isoline_variation: bounds have " +
                                std::to_string(lower.size()) + " and " +
                                std::to_string(upper.size()) + " entries for genotype size " +
                                std::to_string(dim));
  }
  const IsolineNoise noise = take_isoline_noise(rng, static_cast<int>(dim), static_cast<int>(n));
  Eigen::MatrixXf children(dim, n);
  for (Eigen::Index j = 0; j < n; ++j)
    isoline_child(parents1.col(j).data(), parents2.col(j).data(), static_cast<size_t>(dim), noise.key,
                  noise.iso_element(static_cast<uint64_t>(j)), iso_sigma,
                  noise.line_element(static_cast<uint64_t>(j)), line_sigma, lower.data(), upper.data(),
                  children.col(j).data());
  return children;
}

}  // namespace qdfleet
