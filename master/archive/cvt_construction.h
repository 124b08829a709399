// Building a centroidal Voronoi tessellation: Lloyd's k-means with k-means++ seeding over
// points uniform in a box, with Hamerly's bounds. CvtLocator (cell_locator.h) locates cells
// among the centroids this returns.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>

namespace qdfleet {

// Hears how far a long build is ("k-means++ seeding 40%", "k-means iteration 3 of 100: 1234
// points moved").
using CvtProgress = std::function<void(const std::string& phase)>;

struct CvtCentroids {
  Eigen::MatrixXd centroids;  // descriptor_dim x cells
  int iterations = 0;         // Lloyd iterations run
};

// `cells` centroids from `samples` points uniform in [lower, upper], all draws from `key`,
// stopping when no assignment changes or after max_iterations. Same key -> same centroids,
// bit for bit, for any `threads` (0: one a core, at most 8). The arguments are checked by
// the caller (CvtLocator): cells >= 1, samples >= cells, finite bounds with lower < upper.
CvtCentroids cvt_centroids(int cells, int samples, int max_iterations, const Eigen::VectorXd& lower,
                           const Eigen::VectorXd& upper, uint64_t key, const CvtProgress& progress, int threads);

}  // namespace qdfleet
