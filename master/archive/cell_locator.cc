#include "master/archive/cell_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <utility>

#include "common/config_error.h"
#include "common/rng.h"
#include "master/archive/plane_index.h"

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

// ---- Kernels over contiguous arrays. Loops compute every element independently, so the
// compiler vectorises them without -ffast-math; reductions go through Eigen, whose packet
// code reduces in a fixed order (exact for min, one fixed rounding for sums). Results are
// therefore identical on every run of a build.

constexpr int kMaxDimOnStack = 16;

// A small coordinate buffer: on the stack unless the dimension is unusually large.
class Coords {
 public:
  explicit Coords(int dim) : data_(stack_) {
    if (dim > kMaxDimOnStack) {
      heap_.resize(dim);
      data_ = heap_.data();
    }
  }
  Coords(const Coords&) = delete;
  Coords& operator=(const Coords&) = delete;
  double* data() { return data_; }
  double& operator[](int k) { return data_[k]; }

 private:
  double stack_[kMaxDimOnStack];
  std::vector<double> heap_;
  double* data_;
};

constexpr int kBlock = 64;
using Block = Eigen::Array<double, kBlock, 1>;

// d2[j] = |p - x_j|^2 for the `len` points x_j stored as structure of arrays: coordinate k
// of point j at rows[k * stride + j].
template <int kDim>
void block_distances(const double* p, int dim, const double* rows, int stride, int len,
                     double* __restrict d2) {
  if (kDim > 0) {
    // One pass with the coordinates unrolled: each distance stays in a register.
    for (int j = 0; j < len; ++j) {
      double sum = 0;
      for (int k = 0; k < kDim; ++k) {
        const double t = p[k] - rows[static_cast<size_t>(k) * stride + j];
        sum += t * t;
      }
      d2[j] = sum;
    }
  } else {
    for (int j = 0; j < len; ++j) d2[j] = 0;
    for (int k = 0; k < dim; ++k) {
      const double pk = p[k];
      const double* row = rows + static_cast<size_t>(k) * stride;
      for (int j = 0; j < len; ++j) {
        const double t = pk - row[j];
        d2[j] += t * t;
      }
    }
  }
}

// Nearest and second-nearest to p of `count` points stored as structure of arrays. The
// distances are computed a block at a time into a stack buffer; a block is searched further
// only when it beats the current second best, which is rare.
template <int kDim>
TwoNearest two_nearest(const double* p, int dim, const double* rows, int stride, int count) {
  alignas(16) double d2[kBlock];
  TwoNearest best;
  for (int base = 0; base < count; base += kBlock) {
    const int len = std::min(kBlock, count - base);
    // A full block has a compile-time trip count, which -O2 vectorises too.
    if (len == kBlock) {
      block_distances<kDim>(p, dim, rows + base, stride, kBlock, d2);
    } else {
      block_distances<kDim>(p, dim, rows + base, stride, len, d2);
    }
    for (int j = len; j < kBlock; ++j) d2[j] = kInf;
    Eigen::Map<Block> block(d2);
    const double block_first = block.minCoeff();
    if (!(block_first < best.second)) continue;
    int j = 0;
    while (d2[j] != block_first) ++j;
    if (block_first < best.first) {
      d2[j] = kInf;
      best.second = std::min(best.first, block.minCoeff());
      best.first = block_first;
      best.index = base + j;
    } else {
      best.second = block_first;  // first <= block_first < second
    }
  }
  return best;
}

// The kernels specialised for the common descriptor sizes, chosen once per k-means run.
struct Kernels {
  void (*distances)(const double*, int, const double*, int, int, double*);
  TwoNearest (*two_nearest)(const double*, int, const double*, int, int);
};

template <int kDim>
Kernels kernels() {
  return {&block_distances<kDim>, &two_nearest<kDim>};
}

Kernels kernels_for(int dim) {
  switch (dim) {
    case 1: return kernels<1>();
    case 2: return kernels<2>();
    case 3: return kernels<3>();
    case 4: return kernels<4>();
    default: return kernels<0>();
  }
}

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
// CvtLocator

namespace {

// body(begin, end) over [0, n) cut into contiguous ranges of at least `min_per_thread`, one
// thread each (the caller's among them) up to `threads`; the sum of what they return. Each
// index is handled as it would be by one thread, so the results do not depend on the count.
template <class Body>
int split_range(int n, int threads, int min_per_thread, const Body& body) {
  const int t = std::max(1, std::min(threads, n / std::max(1, min_per_thread)));
  if (t == 1) return body(0, n);
  std::vector<int> results(t, 0);
  std::vector<std::thread> pool;
  const auto begin = [&](int w) { return static_cast<int>(static_cast<int64_t>(n) * w / t); };
  for (int w = 1; w < t; ++w) pool.emplace_back([&, w] { results[w] = body(begin(w), begin(w + 1)); });
  results[0] = body(0, begin(1));
  for (std::thread& th : pool) th.join();
  int total = 0;
  for (int r : results) total += r;
  return total;
}

// The sample points of a 2-D k-means++ seeding in buckets, each with the largest distance
// to the nearest centre among its points: a new centre visits only the buckets whose points
// it can bring closer, and computes their distances as the full scan does.
class SeedingGrid {
 public:
  void build(const double* xs, const double* ys, int n) {
    points_.build(xs, ys, n, 48);  // ~1,000 buckets for 50,000 points
    farthest_.assign(points_.buckets(), kInf);
  }
  // near[i] = min(near[i], |centre - point i|^2) for every point.
  void bring_closer(double cx, double cy, double* near) {
    for (int b = 0; b < points_.buckets(); ++b) {
      if (points_.lower_bound(b, cx, cy) > farthest_[b]) continue;  // no point of b changes
      double farthest = -kInf;
      for (int s = points_.begin(b); s < points_.end(b); ++s) {
        const double tx = cx - points_.x(s), ty = cy - points_.y(s);
        const double d2 = tx * tx + ty * ty;
        double& n = near[points_.index(s)];
        n = d2 < n ? d2 : n;
        farthest = std::max(farthest, n);
      }
      farthest_[b] = farthest;
    }
  }

 private:
  PlaneIndex points_;
  std::vector<double> farthest_;
};

// Lloyd's k-means over a fixed sample, with Hamerly's bounds (Hamerly 2010, "Making
// k-means even faster") so that most points skip the scan over all centroids once the
// centroids settle. A point is kept without a scan only when its bounds prove, with a margin
// far above rounding error, that its centroid is strictly the nearest; every other point is
// scanned exactly as brute force would (in 2-D through a PlaneIndex of the centres, which
// finds what the full scan finds). The result is therefore plain Lloyd's. The scans run on
// `threads` threads, each over its own points: the same centroids for any count.
class KMeans {
 public:
  KMeans(std::vector<double> points, int dim, int n, int cells, double margin, int threads)
      : dim_(dim), n_(n), cells_(cells), margin_(margin), threads_(threads), points_(std::move(points)),
        centres_(static_cast<size_t>(dim) * cells), assignment_(n, -1), upper_(n),
        lower_(n), half_gap_(cells), moved_(cells, 0.0), kernels_(kernels_for(dim)) {}

  // k-means++: the first centre uniform over the points, each next one with probability
  // proportional to the squared distance to the nearest centre chosen so far.
  void seed(Rng& rng, const CvtLocator::Progress& progress) {
    std::vector<double> nearest(n_, kInf);
    std::vector<double> d2(dim_ == 2 ? 0 : n_);
    SeedingGrid grid;
    if (dim_ == 2) grid.build(points_.data(), points_.data() + n_, n_);
    Coords p(dim_);
    int pick = static_cast<int>(rng.index(n_));
    const int report_every = std::max(1, cells_ / 100);
    for (int c = 0; c < cells_; ++c) {
      if (progress && c % report_every == 0)
        progress("k-means++ seeding " + std::to_string(100LL * c / cells_) + "%");
      if (c > 0) pick = draw_proportional(nearest, rng);
      get_point(pick, p.data());
      for (int k = 0; k < dim_; ++k) centres_[static_cast<size_t>(k) * cells_ + c] = p[k];
      if (dim_ == 2) {
        grid.bring_closer(p[0], p[1], nearest.data());
        continue;
      }
      kernels_.distances(p.data(), dim_, points_.data(), n_, n_, d2.data());
      double* __restrict near = nearest.data();
      const double* __restrict add = d2.data();
      for (int i = 0; i < n_; ++i) near[i] = add[i] < near[i] ? add[i] : near[i];
    }
  }

  // Runs until no assignment changes or `max_iterations` centroid updates; returns the
  // number of updates.
  int run(int max_iterations, const CvtLocator::Progress& progress) {
    if (max_iterations <= 0) return 0;
    int changed = assign_all();
    int iterations = 0;
    while (changed > 0 && iterations < max_iterations) {
      move_centres();
      ++iterations;
      if (progress)
        progress("k-means iteration " + std::to_string(iterations) + " of at most " +
                 std::to_string(max_iterations) + ": " + std::to_string(changed) + " points moved");
      if (iterations == max_iterations) break;
      changed = reassign();
    }
    return iterations;
  }

  // dim x cells, column-major.
  Eigen::MatrixXd centroids() const {
    Eigen::MatrixXd out(dim_, cells_);
    for (int k = 0; k < dim_; ++k) {
      for (int c = 0; c < cells_; ++c) out(k, c) = centres_[static_cast<size_t>(k) * cells_ + c];
    }
    return out;
  }

 private:
  void get_point(int i, double* p) const {
    for (int k = 0; k < dim_; ++k) p[k] = points_[static_cast<size_t>(k) * n_ + i];
  }

  int draw_proportional(const std::vector<double>& weight, Rng& rng) const {
    const double total = Eigen::Map<const Eigen::ArrayXd>(weight.data(), n_).sum();
    const double u = rng.uniform();
    // Only when every point coincides with a centre; cannot happen with continuous samples.
    if (!(total > 0)) return static_cast<int>(u * n_);
    const double target = u * total;
    double running = 0;
    int last_positive = 0;
    for (int i = 0; i < n_; ++i) {
      running += weight[i];
      if (weight[i] > 0) last_positive = i;
      if (running > target) return i;
    }
    return last_positive;  // rounding left `running` just below `target`
  }

  // Scans all centres for point p; updates its bounds, returns its nearest centre.
  int scan(const double* p, int i) {
    const TwoNearest t = nearest_centres(p);
    upper_[i] = std::sqrt(t.first);
    lower_[i] = std::sqrt(t.second);
    return t.index;
  }

  // The two centres nearest to p, as a scan of all of them finds them.
  TwoNearest nearest_centres(const double* p) const {
    if (dim_ == 2) return plane_.two_nearest(p[0], p[1]);
    return kernels_.two_nearest(p, dim_, centres_.data(), cells_, cells_);
  }

  // Call whenever the centres have moved.
  void index_centres() {
    if (dim_ == 2) plane_.build(centres_.data(), centres_.data() + cells_, cells_);
  }

  int assign_all() {
    index_centres();
    split_range(n_, threads_, kPointsPerThread, [this](int begin, int end) {
      Coords p(dim_);
      for (int i = begin; i < end; ++i) {
        get_point(i, p.data());
        assignment_[i] = scan(p.data(), i);
      }
      return 0;
    });
    return n_;
  }

  // New centroids = means of their points (empty clusters stay put); records how far
  // each moved.
  void move_centres() {
    std::vector<double> sums(static_cast<size_t>(dim_) * cells_, 0.0);
    std::vector<int> counts(cells_, 0);
    for (int i = 0; i < n_; ++i) ++counts[assignment_[i]];
    for (int k = 0; k < dim_; ++k) {
      const double* row = points_.data() + static_cast<size_t>(k) * n_;
      double* sum = sums.data() + static_cast<size_t>(k) * cells_;
      for (int i = 0; i < n_; ++i) sum[assignment_[i]] += row[i];
    }
    std::fill(moved_.begin(), moved_.end(), 0.0);
    for (int k = 0; k < dim_; ++k) {
      double* centre = centres_.data() + static_cast<size_t>(k) * cells_;
      const double* sum = sums.data() + static_cast<size_t>(k) * cells_;
      for (int c = 0; c < cells_; ++c) {
        if (counts[c] == 0) continue;
        const double updated = sum[c] / counts[c];
        const double step = updated - centre[c];
        moved_[c] += step * step;
        centre[c] = updated;
      }
    }
    for (int c = 0; c < cells_; ++c) moved_[c] = std::sqrt(moved_[c]);
  }

  // half_gap_[c] = half the distance from centre c to its nearest other centre.
  void compute_half_gaps() {
    split_range(cells_, threads_, kCentresPerThread, [this](int begin, int end) {
      Coords centre(dim_);
      for (int c = begin; c < end; ++c) {
        for (int k = 0; k < dim_; ++k) centre[k] = centres_[static_cast<size_t>(k) * cells_ + c];
        // The nearest is c itself (or a duplicate of it); the second is the gap.
        const TwoNearest t = nearest_centres(centre.data());
        half_gap_[c] = 0.5 * std::sqrt(t.second);
      }
      return 0;
    });
  }

  // One Hamerly pass after move_centres(); returns how many points changed centre.
  int reassign() {
    index_centres();
    compute_half_gaps();
    int farthest = 0;
    for (int c = 1; c < cells_; ++c) {
      if (moved_[c] > moved_[farthest]) farthest = c;
    }
    double second_farthest = 0;
    for (int c = 0; c < cells_; ++c) {
      if (c != farthest) second_farthest = std::max(second_farthest, moved_[c]);
    }
    const double max_move = moved_[farthest];

    return split_range(n_, threads_, kPointsPerThread, [&](int begin, int end) {
      Coords p(dim_);
      int changed = 0;
      for (int i = begin; i < end; ++i) {
        const int a = assignment_[i];
        upper_[i] += moved_[a];
        lower_[i] -= a == farthest ? second_farthest : max_move;
        const double bound = std::max(lower_[i], half_gap_[a]);
        if (upper_[i] + margin_ < bound) continue;
        get_point(i, p.data());
        double own = 0;
        for (int k = 0; k < dim_; ++k) {
          const double t = p[k] - centres_[static_cast<size_t>(k) * cells_ + a];
          own += t * t;
        }
        upper_[i] = std::sqrt(own);
        if (upper_[i] + margin_ < bound) continue;
        const int nearest = scan(p.data(), i);
        if (nearest != a) {
          assignment_[i] = nearest;
          ++changed;
        }
      }
      return changed;
    });
  }

  // Below these a thread costs more than it saves.
  static constexpr int kPointsPerThread = 4096, kCentresPerThread = 128;

  const int dim_, n_, cells_;
  const double margin_;
  const int threads_;
  std::vector<double> points_;   // dim x n, row k contiguous
  std::vector<double> centres_;  // dim x cells, row k contiguous
  std::vector<int> assignment_;
  std::vector<double> upper_;    // >= distance to the assigned centre
  std::vector<double> lower_;    // <= distance to every other centre
  std::vector<double> half_gap_;
  std::vector<double> moved_;
  const Kernels kernels_;
  PlaneIndex plane_;  // the centres, when dim_ == 2
};

}  // namespace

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

  const int dim = static_cast<int>(lower.size());
  Rng rng(derive_key(key, 1));
  std::vector<double> points(static_cast<size_t>(dim) * samples);
  for (int i = 0; i < samples; ++i) {
    for (int k = 0; k < dim; ++k) {
      points[static_cast<size_t>(k) * samples + i] =
          lower[k] + (upper[k] - lower[k]) * rng.uniform();
    }
  }
  // Rounding in Hamerly's bounds is ~1e-15 of the box size; the margin dwarfs it.
  const double margin = 1e-9 * (upper - lower).norm();
  if (threads <= 0) threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u));
  KMeans kmeans(std::move(points), dim, samples, cells, margin, threads);
  kmeans.seed(rng, progress);
  iterations_ = kmeans.run(max_iterations, progress);
  centroids_ = kmeans.centroids();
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
