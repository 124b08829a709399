#include "master/archive/plane_index.h"

#include <algorithm>
#include <cmath>

namespace qdfleet {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// The bucket of coordinate v on a grid of n buckets of width w from v0 (clamped).
int bucket_of(double v, double v0, double w, int n) {
  const double t = (v - v0) / w;
  if (!(t > 0)) return 0;
  if (t >= n) return n - 1;
  return static_cast<int>(t);
}
}  // namespace

void PlaneIndex::build(const double* xs, const double* ys, int count, double per_bucket) {
  const auto [xmin, xmax] = std::minmax_element(xs, xs + count);
  const auto [ymin, ymax] = std::minmax_element(ys, ys + count);
  // Two points a bucket by default: the two nearest are then mostly within one ring.
  const int side = std::max(1, static_cast<int>(std::sqrt(count / per_bucket)));
  x0_ = *xmin;
  y0_ = *ymin;
  const double extent_x = *xmax - *xmin, extent_y = *ymax - *ymin;
  nx_ = extent_x > 0 ? side : 1;
  ny_ = extent_y > 0 ? side : 1;
  wx_ = extent_x > 0 ? extent_x / nx_ : 1.0;
  wy_ = extent_y > 0 ? extent_y / ny_ : 1.0;
  slack_ = 1e-9 * (extent_x + extent_y + wx_ + wy_);

  const size_t buckets = static_cast<size_t>(nx_) * ny_;
  std::vector<int> bucket(count);
  start_.assign(buckets + 1, 0);
  for (int p = 0; p < count; ++p) {
    bucket[p] = bucket_x(xs[p]) + nx_ * bucket_y(ys[p]);
    ++start_[bucket[p] + 1];
  }
  for (size_t b = 0; b < buckets; ++b) start_[b + 1] += start_[b];
  index_.resize(count);
  x_.resize(count);
  y_.resize(count);
  box_lo_x_.assign(buckets, kInf);
  box_lo_y_.assign(buckets, kInf);
  box_hi_x_.assign(buckets, -kInf);
  box_hi_y_.assign(buckets, -kInf);
  std::vector<int> next(start_.begin(), start_.end() - 1);
  for (int p = 0; p < count; ++p) {  // increasing p: each bucket's indices stay sorted
    const int b = bucket[p];
    const int slot = next[b]++;
    index_[slot] = p;
    x_[slot] = xs[p];
    y_[slot] = ys[p];
    box_lo_x_[b] = std::min(box_lo_x_[b], xs[p]);
    box_hi_x_[b] = std::max(box_hi_x_[b], xs[p]);
    box_lo_y_[b] = std::min(box_lo_y_[b], ys[p]);
    box_hi_y_[b] = std::max(box_hi_y_[b], ys[p]);
  }
}

int PlaneIndex::bucket_x(double x) const { return bucket_of(x, x0_, wx_, nx_); }
int PlaneIndex::bucket_y(double y) const { return bucket_of(y, y0_, wy_, ny_); }

double PlaneIndex::lower_bound(int b, double px, double py) const {
  // Rounding is monotone, so no point of the box computes a smaller distance than this.
  const double dx = std::max({0.0, box_lo_x_[b] - px, px - box_hi_x_[b]});
  const double dy = std::max({0.0, box_lo_y_[b] - py, py - box_hi_y_[b]});
  return dx * dx + dy * dy;
}

void PlaneIndex::search_bucket(int i, int j, double px, double py, TwoNearest& best) const {
  const int b = i + nx_ * j;
  if (lower_bound(b, px, py) > best.second) return;
  for (int s = start_[b]; s < start_[b + 1]; ++s) {
    // As the full scan computes it: (px - x)^2 + (py - y)^2, left to right.
    const double tx = px - x_[s];
    const double ty = py - y_[s];
    best.offer(index_[s], tx * tx + ty * ty);
  }
}

TwoNearest PlaneIndex::two_nearest(double px, double py) const {
  const int ix = bucket_x(px), iy = bucket_y(py);
  TwoNearest best;
  search_bucket(ix, iy, px, py, best);
  for (int r = 1;; ++r) {
    // Every bucket of ring r lies beyond an edge of the square of rings < r around
    // (ix, iy), on a side that has buckets beyond it: the nearest such edge bounds them all.
    double bound = kInf;
    if (ix - r >= 0) bound = std::min(bound, px - (x0_ + (ix - r + 1) * wx_));
    if (ix + r < nx_) bound = std::min(bound, x0_ + (ix + r) * wx_ - px);
    if (iy - r >= 0) bound = std::min(bound, py - (y0_ + (iy - r + 1) * wy_));
    if (iy + r < ny_) bound = std::min(bound, y0_ + (iy + r) * wy_ - py);
    if (bound == kInf) break;  // no buckets left
    const double clear = bound - slack_;
    if (clear > 0 && clear * clear > best.second) break;
    const int i_lo = std::max(0, ix - r), i_hi = std::min(nx_ - 1, ix + r);
    if (iy - r >= 0)
      for (int i = i_lo; i <= i_hi; ++i) search_bucket(i, iy - r, px, py, best);
    if (iy + r < ny_)
      for (int i = i_lo; i <= i_hi; ++i) search_bucket(i, iy + r, px, py, best);
    const int j_lo = std::max(0, iy - r + 1), j_hi = std::min(ny_ - 1, iy + r - 1);
    if (ix - r >= 0)
      for (int j = j_lo; j <= j_hi; ++j) search_bucket(ix - r, j, px, py, best);
    if (ix + r < nx_)
      for (int j = j_lo; j <= j_hi; ++j) search_bucket(ix + r, j, px, py, best);
  }
  return best;
}

}  // namespace qdfleet
