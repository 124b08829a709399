// Iso+LineDD variation (Vassiliades & Mouret 2018; the operator of Lim et al. 2022, MEMES):
//   child = x1 + iso_sigma * N(0, I) + line_sigma * N(0, 1) * (x2 - x1)
// with one scalar line noise per child, then clipped to the genotype bounds.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace qdfleet {

class Rng;

// Where the noise of a generation's n children lies: one draw of n * dim + n normals from
// the Rng's position, the iso normals child by child, then one line normal per child. A
// child is then a function of its parents and these positions alone (isoline_child in
// common/variation/es_noise.h), so a worker can rebuild it from them.
struct IsolineNoise {
  uint64_t key = 0;
  uint64_t first = 0;  // stream element of the draw's first normal
  uint64_t dim = 0;
  uint64_t n = 0;
  uint64_t iso_element(uint64_t j) const { return first + j * dim; }
  uint64_t line_element(uint64_t j) const { return first + n * dim + j; }
};
// Takes that draw's positions from `rng`, which moves past them.
IsolineNoise take_isoline_noise(Rng& rng, int genotype_dim, int n);

// parents1, parents2: genotype_dim x n. Returns genotype_dim x n children. Throws
// std::invalid_argument on mismatched shapes. Draws n * genotype_dim + n normals from rng
// (take_isoline_noise).
Eigen::MatrixXf isoline_variation(const Eigen::MatrixXf& parents1, const Eigen::MatrixXf& parents2,
                                  float iso_sigma, float line_sigma,
                                  const Eigen::VectorXf& lower, const Eigen::VectorXf& upper,
                                  Rng& rng);

}  // namespace qdfleet
