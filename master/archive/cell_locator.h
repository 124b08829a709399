// Maps a descriptor to the index of its archive cell. Two tessellations: a regular grid
// (closed-form index) and a CVT (nearest centroid). Both expose their centroids, which the
// checkpoint stores and plots use.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "master/archive/cvt_construction.h"

namespace qdfleet {

class CellLocator {
 public:
  virtual ~CellLocator() = default;
  // descriptor_dim x cells, one column per cell.
  const Eigen::MatrixXd& centroids() const { return centroids_; }
  int cells() const { return static_cast<int>(centroids_.cols()); }
  int descriptor_dim() const { return static_cast<int>(centroids_.rows()); }
  // Index of the cell whose centre is nearest to the finite descriptor d (squared
  // Euclidean; ties go to the lower index). Descriptors outside the box map to the nearest
  // border cell. Thread-compatible (const).
  virtual int locate(const double* d) const = 0;

 protected:
  Eigen::MatrixXd centroids_;
};

// Regular grid over [lower, upper] with shape (n_1..n_d). Centres of dimension k at
// lower + (upper - lower) * (i + 0.5) / n_k; flat index with the FIRST dimension varying
// fastest. Throws ConfigError on an empty shape, a zero entry, lower >= upper, a shape
// whose dimension differs from the bounds', or more than 2^31 - 1 cells.
class GridLocator final : public CellLocator {
 public:
  GridLocator(const std::vector<uint32_t>& shape, const Eigen::VectorXd& lower,
              const Eigen::VectorXd& upper);
  int locate(const double* d) const override;
  const std::vector<uint32_t>& shape() const { return shape_; }

 private:
  std::vector<uint32_t> shape_;
  Eigen::VectorXd lower_, width_;
};

// Centroidal Voronoi tessellation: `cells` centroids from Lloyd's k-means
// (cvt_construction.h: k-means++ seeding) over `samples` points uniform in [lower, upper], all draws from `key`, stopping
// when no assignment changes or after max_iterations. Same key -> same centroids, bit for
// bit. Throws ConfigError when cells < 1, samples < cells, or lower >= upper.
// `progress`, if set, hears how far the seeding and the iterations are ("k-means++ seeding
// 40%", "k-means iteration 3 of 100: 1234 points moved"), for set-ups that take minutes.
// The assignments run on `threads` threads (0: one a core, at most 8); the centroids are
// the same for any count.
class CvtLocator final : public CellLocator {
 public:
  using Progress = CvtProgress;
  CvtLocator(int cells, int samples, int max_iterations, const Eigen::VectorXd& lower,
             const Eigen::VectorXd& upper, uint64_t key, const Progress& progress = {}, int threads = 0);
  // From stored centroids (checkpoint resume). Throws ConfigError when empty.
  explicit CvtLocator(Eigen::MatrixXd centroids);
  // The nearest of all centroids; in 2-D, found among the few centroids that can be nearest
  // to some point of a bucket around d (the same cell: buckets only skip the others).
  int locate(const double* d) const override;
  int iterations_run() const { return iterations_; }

 private:
  static constexpr int kMinBucketedCells = 64;
  Eigen::VectorXd squared_norms_;  // |c_j|^2, for the |c|^2 - 2 c.d ranking
  int iterations_ = 0;
  // 2-D: bucket_side_ x bucket_side_ buckets from bucket_origin_, row by row; bucket b's
  // candidates are bucket_cells_[bucket_start_[b] .. bucket_start_[b + 1]), their centroids
  // and norms copied alongside. bucket_side_ 0: no buckets.
  int bucket_side_ = 0;
  Eigen::Vector2d bucket_origin_, bucket_width_;
  std::vector<int> bucket_start_, bucket_cells_;
  std::vector<double> bucket_centres_, bucket_norms_;
  void prepare();
  void build_buckets();
};

}  // namespace qdfleet
