// The nearest and second-nearest of a set of points in the plane, found as a scan of all of
// them finds them (the same squared distances bit for bit, the lowest index among equal
// minima) while visiting only the grid buckets around the query. k-means on 2-D
// descriptors asks this for every point whose bounds fail, and the centres move every
// iteration, so building costs one counting sort.
#pragma once

#include <limits>
#include <vector>

namespace qdfleet {

struct TwoNearest {
  int index = 0;                                           // lowest index among the minima
  double first = std::numeric_limits<double>::infinity();   // smallest squared distance
  double second = std::numeric_limits<double>::infinity();  // smallest over the other indices
  // Takes point j at squared distance d2 into account, in any order of j.
  void offer(int j, double d2) {
    if (d2 < first || (d2 == first && j < index)) {
      second = first;
      first = d2;
      index = j;
    } else if (d2 < second) {
      second = d2;
    }
  }
};

class PlaneIndex {
 public:
  // Indexes `count` >= 1 points, point j at (xs[j], ys[j]), all finite, about
  // `per_bucket` a bucket. The arrays are copied.
  void build(const double* xs, const double* ys, int count, double per_bucket = 2);
  TwoNearest two_nearest(double px, double py) const;

  // The buckets, for a caller's own search: bucket b holds positions [begin(b), end(b)),
  // position s being point index(s) at (x(s), y(s)).
  int buckets() const { return static_cast<int>(start_.size()) - 1; }
  int begin(int b) const { return start_[b]; }
  int end(int b) const { return start_[b + 1]; }
  int index(int s) const { return index_[s]; }
  double x(int s) const { return x_[s]; }
  double y(int s) const { return y_[s]; }
  // No point of bucket b computes a squared distance (px - x)^2 + (py - y)^2 below this
  // (+inf for an empty bucket).
  double lower_bound(int b, double px, double py) const;

 private:
  int bucket_x(double x) const;
  int bucket_y(double y) const;
  // Offers bucket (i, j)'s points unless its bounding box is farther than `best.second`.
  void search_bucket(int i, int j, double px, double py, TwoNearest& best) const;

  int nx_ = 0, ny_ = 0;
  double x0_ = 0, y0_ = 0, wx_ = 0, wy_ = 0;
  double slack_ = 0;          // far above the rounding in a bucket's nominal bounds
  std::vector<int> start_;    // bucket b's points are [start_[b], start_[b + 1]), b = i + nx_ * j
  std::vector<int> index_;    // their indices, increasing within a bucket
  std::vector<double> x_, y_;  // their coordinates, in the same order
  // Each bucket's bounding box over its points (empty: +inf/-inf), exact where the
  // nominal grid lines are rounded.
  std::vector<double> box_lo_x_, box_hi_x_, box_lo_y_, box_hi_y_;
};

}  // namespace qdfleet
