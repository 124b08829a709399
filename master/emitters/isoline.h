// Iso+LineDD variation (Vassiliades & Mouret 2018; the operator of Lim et al. 2022, MEMES):
//   child = x1 + iso_sigma * N(0, I) + line_sigma * N(0, 1) * (x2 - x1)
// with one scalar line noise per child, then clipped to the genotype bounds.
#pragma once

#include <Eigen/Core>

namespace qdfleet {

class Rng;

// parents1, parents2: genotype_dim x n. Returns genotype_dim x n children. Throws
// std::invalid_argument on mismatched shapes. Draws n * genotype_dim + n normals from rng.
Eigen::MatrixXf isoline_variation(const Eigen::MatrixXf& parents1, const Eigen::MatrixXf& parents2,
                                  float iso_sigma, float line_sigma,
                                  const Eigen::VectorXf& lower, const Eigen::VectorXf& upper,
                                  Rng& rng);

}  // namespace qdfleet
