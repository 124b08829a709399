#include "master/archive/cvt_construction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <utility>

#include "common/rng.h"
#include "master/archive/coords.h"
#include "master/archive/plane_index.h"

namespace qdfleet {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- Kernels over contiguous arrays. Loops compute every element independently, so the
// compiler vectorises them without -ffast-math; reductions go through Eigen, whose packet
// code reduces in a fixed order (exact for min, one fixed rounding for sums). Results are
// therefore identical on every run of a build.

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
  void seed(Rng& rng, const CvtProgress& progress) {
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
  int run(int max_iterations, const CvtProgress& progress) {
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

CvtCentroids cvt_centroids(int cells, int samples, int max_iterations, const Eigen::VectorXd& lower,
                           const Eigen::VectorXd& upper, uint64_t key, const CvtProgress& progress, int threads) {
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
  CvtCentroids out;
  out.iterations = kmeans.run(max_iterations, progress);
  out.centroids = kmeans.centroids();
  return out;
}

}  // namespace qdfleet
