#include "master/archive/cell_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "common/config_error.h"
#include "master/archive/coords.h"
#include "master/archive/cvt_construction.h"

namespace qdfleet {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr uint64_t kMaxCells = 2147483647;  // cell indices are int

void check_bounds(const char* what, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  if (lower.size() == 0) throw ConfigError(std::string(what) + ": descriptor bounds are empty");
  if (lower.size() != upper.size()) {
    throw ConfigError(std::string(what) + ": descriptor lower bound has " +
                      std::to_string(lower.size()) + " entries but upper bound has " +
                      std::to_string(upper.size()));
  }
  for (Eigen::Index k = 0; k < lower.size(); ++k) {
    if (!std::isfinite(lower[k]) || !std::isfinite(upper[k]) || !(lower[k] < upper[k])) {
      throw ConfigError(std::string(what) + ": descriptor bounds of dimension " +
                        std::to_string(k) + " must be finite with lower < upper, got [" +
                        std::to_string(lower[k]) + ", " + std::to_string(upper[k]) + "]");
    }
  }
}

constexpr int kBlock = 64;
using Block = Eigen::Array<double, kBlock, 1>;

// ---- locate() kernel on the d x C column-major centroid matrix, ranking cells by
// |c|^2 - 2 c.d (the |d|^2 term is common to all cells). Scores are computed a block at a
// time into a stack buffer; a block is searched for its first minimum only when it beats the
// best so far, which keeps the lowest index on exact ties.

// score[j] = |c_j|^2 - 2 c_j.d for `len` centres stored column by column (as Eigen does).
template <int kDim>
inline void block_scores(const double* centres, const double* norms, int dim,
                         const double* minus_two_d, int len, double* __restrict score) {
  const int D = kDim > 0 ? kDim : dim;
  for (int j = 0; j < len; ++j) {
    double s = norms[j];
    for (int k = 0; k < D; ++k) s += centres[j * D + k] * minus_two_d[k];
    score[j] = s;
  }
}

template <int kDim>
int nearest_by_score(const double* centres, const double* norms, int cells, int dim,
                     const double* d) {
  const int D = kDim > 0 ? kDim : dim;
  Coords minus_two_d(D);
  for (int k = 0; k < D; ++k) minus_two_d[k] = -2.0 * d[k];

  double score[kBlock];
  double best = kInf;
  int best_index = 0;
  for (int base = 0; base < cells; base += kBlock) {
    const int len = std::min(kBlock, cells - base);
    const double* c = centres + static_cast<size_t>(base) * D;
    const double* n = norms + base;
    if (len == kBlock) {
      block_scores<kDim>(c, n, D, minus_two_d.data(), kBlock, score);
    } else {
      block_scores<kDim>(c, n, D, minus_two_d.data(), len, score);
    }
    for (int j = len; j < kBlock; ++j) score[j] = kInf;
    const double block_best = Eigen::Map<const Block>(score).minCoeff();
    if (block_best < best) {
      best = block_best;
      int j = 0;
      while (score[j] != block_best) ++j;
      best_index = base + j;
    }
  }
  return best_index;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// GridLocator

GridLocator::GridLocator(const std::vector<uint32_t>& shape, const Eigen::VectorXd& lower,
                         const Eigen::VectorXd& upper)
    : shape_(shape) {
  if (shape.empty()) throw ConfigError("grid: shape is empty");
  if (static_cast<Eigen::Index>(shape.size()) != lower.size()) {
    throw ConfigError("grid: shape has " + std::to_string(shape.size()) +
                      " dimensions but the descriptor bounds have " +
                      std::to_string(lower.size()));
  }
  check_bounds("grid", lower, upper);
  uint64_t total = 1;
  for (size_t k = 0; k < shape.size(); ++k) {
    if (shape[k] == 0) throw ConfigError("grid: shape entry " + std::to_string(k) + " is 0");
    total *= shape[k];  // no overflow: total <= kMaxCells before, shape[k] < 2^32
    if (total > kMaxCells) {
      throw ConfigError("grid: more than 2^31 - 1 cells");
    }
  }
  lower_ = lower;
  width_ = upper - lower;

  const int dim = static_cast<int>(shape.size());
  const int cells = static_cast<int>(total);
  centroids_.resize(dim, cells);
  for (int c = 0; c < cells; ++c) {
    int64_t rest = c;
    for (int k = 0; k < dim; ++k) {
      const int64_t i = rest % shape[k];
      rest /= shape[k];
      centroids_(k, c) = lower[k] + width_[k] * (static_cast<double>(i) + 0.5) / shape[k];
    }
  }
}

int GridLocator::locate(const double* d) const {
  int64_t index = 0;
  int64_t stride = 1;
  for (size_t k = 0; k < shape_.size(); ++k) {
    const int64_t n = shape_[k];
    const double t = (d[k] - lower_[k]) / width_[k] * static_cast<double>(n);
    int64_t i;
    if (!(t > 0)) {
      i = 0;
    } else if (t >= static_cast<double>(n)) {
      i = n - 1;
    } else {
      i = static_cast<int64_t>(t);
      // On a boundary both neighbouring centres are equally near: take the lower one.
      if (i > 0 && t == static_cast<double>(i)) --i;
    }
    index += i * stride;
    stride *= n;
  }
  return static_cast<int>(index);
}

// ---------------------------------------------------------------------------------------
// CvtLocator (its centroids: cvt_construction.cc)

CvtLocator::CvtLocator(int cells, int samples, int max_iterations, const Eigen::VectorXd& lower,
                       const Eigen::VectorXd& upper, uint64_t key, const Progress& progress, int threads) {
  if (cells < 1) throw ConfigError("cvt: cells must be >= 1, got " + std::to_string(cells));
  if (samples < cells) {
    throw ConfigError("cvt: samples (" + std::to_string(samples) +
                      ") must be at least the number of cells (" + std::to_string(cells) + ")");
  }
  if (max_iterations < 0) {
    throw ConfigError("cvt: max_iterations must be >= 0, got " + std::to_string(max_iterations));
  }
  check_bounds("cvt", lower, upper);
  CvtCentroids built = cvt_centroids(cells, samples, max_iterations, lower, upper, key, progress, threads);
  iterations_ = built.iterations;
  centroids_ = std::move(built.centroids);
  prepare();
}

CvtLocator::CvtLocator(Eigen::MatrixXd centroids) {
  if (centroids.rows() == 0 || centroids.cols() == 0) {
    throw ConfigError("cvt: stored centroids are empty");
  }
  if (static_cast<uint64_t>(centroids.cols()) > kMaxCells) {
    throw ConfigError("cvt: more than 2^31 - 1 stored centroids");
  }
  if (!centroids.allFinite()) throw ConfigError("cvt: stored centroids are not all finite");
  centroids_ = std::move(centroids);
  prepare();
}

void CvtLocator::prepare() {
  squared_norms_ = centroids_.colwise().squaredNorm().transpose();
  if (descriptor_dim() == 2 && cells() >= kMinBucketedCells) build_buckets();
}

// A bucket's candidates are the centroids that can be nearest to some point of the bucket's
// box: a centroid whose distance to the box exceeds the smallest distance any centroid has
// to the box's farthest point (by more than a margin far above the rounding of locate()'s
// scores) is nearer to no point of the box than that one. Buckets tile the centroids'
// bounding box grown by half its size on every side, about one centroid to a bucket; each
// takes its candidates from those of the coarse bucket of 4 x 4 it lies in (a centroid
// that can be nearest in the small box can be in the large one).
void CvtLocator::build_buckets() {
  constexpr int kCoarse = 4;
  const int count = cells();
  const int coarse_side = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(count)) / 2)));
  const int side = kCoarse * coarse_side;
  const Eigen::Vector2d low = centroids_.rowwise().minCoeff(), high = centroids_.rowwise().maxCoeff();
  const Eigen::Vector2d extent = (high - low).cwiseMax(1e-12 * (1 + low.cwiseAbs().maxCoeff()));
  bucket_origin_ = low - 0.5 * extent;
  bucket_width_ = 2 * extent / side;
  const double reach = (bucket_origin_.cwiseAbs().cwiseMax((bucket_origin_ + side * bucket_width_).cwiseAbs())).norm();
  const double max_norm = squared_norms_.maxCoeff();
  const double margin = 1e-9 * (1 + max_norm + 2 * std::sqrt(max_norm) * reach);
  const double* c = centroids_.data();
  const double* n = squared_norms_.data();
  // The candidates among `from` (in index order, which they keep) for the box of `span`
  // x `span` buckets from bucket (bx, by), grown by a hair: a point rounded into one of
  // them is inside it.
  const auto candidates = [&](const std::vector<int>& from, int bx, int by, int span) {
    const double grow = 1e-9;
    const double x0 = bucket_origin_[0] + (bx - grow) * bucket_width_[0];
    const double x1 = bucket_origin_[0] + (bx + span + grow) * bucket_width_[0];
    const double y0 = bucket_origin_[1] + (by - grow) * bucket_width_[1];
    const double y1 = bucket_origin_[1] + (by + span + grow) * bucket_width_[1];
    // The squared distances from centroid j to the box's nearest and farthest points.
    const auto reach_of = [&](int j, bool farthest) {
      const double cx = c[2 * j], cy = c[2 * j + 1];
      const double dx = farthest ? std::max(cx - x0, x1 - cx) : std::max({0.0, x0 - cx, cx - x1});
      const double dy = farthest ? std::max(cy - y0, y1 - cy) : std::max({0.0, y0 - cy, cy - y1});
      return dx * dx + dy * dy;
    };
    double nearest_farthest = kInf;
    for (int j : from) nearest_farthest = std::min(nearest_farthest, reach_of(j, true));
    std::vector<int> kept;
    for (int j : from)
      if (reach_of(j, false) <= nearest_farthest + margin) kept.push_back(j);
    return kept;
  };
  std::vector<int> all(count);
  for (int j = 0; j < count; ++j) all[j] = j;
  std::vector<std::vector<int>> coarse(static_cast<size_t>(coarse_side) * coarse_side);
  for (int cy = 0; cy < coarse_side; ++cy)
    for (int cx = 0; cx < coarse_side; ++cx)
      coarse[static_cast<size_t>(cy) * coarse_side + cx] = candidates(all, kCoarse * cx, kCoarse * cy, kCoarse);
  bucket_start_.assign(1, 0);
  bucket_cells_.clear();
  bucket_centres_.clear();
  bucket_norms_.clear();
  for (int by = 0; by < side; ++by)
    for (int bx = 0; bx < side; ++bx) {
      const std::vector<int>& parent = coarse[static_cast<size_t>(by / kCoarse) * coarse_side + bx / kCoarse];
      for (int j : candidates(parent, bx, by, 1)) {
        bucket_cells_.push_back(j);
        bucket_centres_.insert(bucket_centres_.end(), c + 2 * j, c + 2 * j + 2);
        bucket_norms_.push_back(n[j]);
      }
      bucket_start_.push_back(static_cast<int>(bucket_cells_.size()));
    }
  bucket_side_ = side;
}

int CvtLocator::locate(const double* d) const {
  const double* c = centroids_.data();
  const double* n = squared_norms_.data();
  const int count = cells();
  if (bucket_side_ > 0) {
    const double fx = std::floor((d[0] - bucket_origin_[0]) / bucket_width_[0]);
    const double fy = std::floor((d[1] - bucket_origin_[1]) / bucket_width_[1]);
    if (fx >= 0 && fy >= 0 && fx < bucket_side_ && fy < bucket_side_) {
      // The same search as below among the bucket's candidates: the same nearest.
      const int b = static_cast<int>(fy) * bucket_side_ + static_cast<int>(fx);
      const int first = bucket_start_[b], m = bucket_start_[b + 1] - first;
      return bucket_cells_[first + nearest_by_score<2>(bucket_centres_.data() + 2 * static_cast<size_t>(first),
                                                       bucket_norms_.data() + first, m, 2, d)];
    }
  }
  switch (descriptor_dim()) {
    case 1: return nearest_by_score<1>(c, n, count, 1, d);
    case 2: return nearest_by_score<2>(c, n, count, 2, d);
    case 3: return nearest_by_score<3>(c, n, count, 3, d);
    case 4: return nearest_by_score<4>(c, n, count, 4, d);
    default: return nearest_by_score<0>(c, n, count, descriptor_dim(), d);
  }
}

}  // namespace qdfleet
