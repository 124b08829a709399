#include "master/emitters/isoline.h"

#include <stdexcept>
#include <string>

#include "common/rng.h"

namespace qdfleet {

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

  // One draw for all noise, iso normals column by column then one line normal per child,
  // so the children are a function of the Rng position alone.
  Eigen::VectorXf noise(dim * n + n);
  rng.normals(noise.data(), static_cast<size_t>(noise.size()));
  const Eigen::Map<const Eigen::MatrixXf> iso(noise.data(), dim, n);
  const Eigen::Map<const Eigen::RowVectorXf> line(noise.data() + dim * n, n);

  Eigen::MatrixXf children(dim, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    children.col(j) = (parents1.col(j) + iso_sigma * iso.col(j) +
                       (line_sigma * line[j]) * (parents2.col(j) - parents1.col(j)))
                          .cwiseMax(lower)
                          .cwiseMin(upper);
  }
  return children;
}

}  // namespace qdfleet
