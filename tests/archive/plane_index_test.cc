#include "master/archive/plane_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "common/rng.h"

namespace qdfleet {
namespace {

// What a scan of every point finds: the smallest squared distance, the lowest index that
// has it, and the smallest over every other index.
TwoNearest scan_all(const std::vector<double>& xs, const std::vector<double>& ys, double px, double py) {
  TwoNearest best;
  std::vector<double> d2(xs.size());
  for (size_t j = 0; j < xs.size(); ++j) {
    const double tx = px - xs[j], ty = py - ys[j];
    d2[j] = tx * tx + ty * ty;
    if (d2[j] < best.first) {
      best.first = d2[j];
      best.index = static_cast<int>(j);
    }
  }
  for (size_t j = 0; j < xs.size(); ++j)
    if (static_cast<int>(j) != best.index && d2[j] < best.second) best.second = d2[j];
  return best;
}

void expect_as_scan(const std::vector<double>& xs, const std::vector<double>& ys, Rng& rng, int queries,
                    double lo, double hi) {
  PlaneIndex index;
  index.build(xs.data(), ys.data(), static_cast<int>(xs.size()));
  for (int q = 0; q < queries; ++q) {
    // Queries on the points themselves too (the k-means half gaps ask those).
    const bool on_point = q % 4 == 0;
    const size_t j = rng.index(xs.size());
    const double px = on_point ? xs[j] : lo + (hi - lo) * rng.uniform();
    const double py = on_point ? ys[j] : lo + (hi - lo) * rng.uniform();
    const TwoNearest want = scan_all(xs, ys, px, py);
    const TwoNearest got = index.two_nearest(px, py);
    ASSERT_EQ(got.index, want.index) << "query (" << px << ", " << py << ")";
    ASSERT_EQ(got.first, want.first);
    ASSERT_EQ(got.second, want.second);
  }
}

TEST(PlaneIndex, FindsWhatAScanOfEveryPointFinds) {
  Rng rng(5);
  for (int count : {1, 2, 3, 17, 1024, 5000}) {
    std::vector<double> xs(count), ys(count);
    for (int j = 0; j < count; ++j) {
      xs[j] = rng.uniform();
      ys[j] = rng.uniform();
    }
    // Queries well outside the points' box as well as inside it.
    expect_as_scan(xs, ys, rng, 2000, -0.5, 1.5);
  }
}

TEST(PlaneIndex, KeepsTheLowestIndexOnTiesAndCountsDuplicatesAsSecond) {
  Rng rng(6);
  // Points on a lattice, every point twice: second == first at every point. Indices run
  // with the coordinates and against them, so that a tie's lower index lies in the query's
  // own bucket in one order and in a neighbouring one in the other.
  for (const double direction : {1.0, -1.0}) {
    std::vector<double> xs, ys;
    for (int copy = 0; copy < 2; ++copy)
      for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j) {
          xs.push_back(direction * i * 0.25);
          ys.push_back(direction * j * 0.25);
        }
    expect_as_scan(xs, ys, rng, 3000, -6, 6);
    // Queries halfway between lattice points: two or four equally near.
    PlaneIndex index;
    index.build(xs.data(), ys.data(), static_cast<int>(xs.size()));
    for (int i = 0; i < 19; ++i)
      for (int j = 0; j < 20; ++j) {
        const double px = direction * (i + 0.5) * 0.25, py = direction * j * 0.25;
        for (const auto& [x, y] : {std::pair{px, py}, std::pair{py, px}}) {
          const TwoNearest got = index.two_nearest(x, y);
          const TwoNearest want = scan_all(xs, ys, x, y);
          ASSERT_EQ(got.index, want.index) << "query (" << x << ", " << y << ")";
          ASSERT_EQ(got.first, want.first);
          ASSERT_EQ(got.second, got.first);
        }
      }
  }
}

TEST(PlaneIndex, HandlesPointsOnALineOrAllInOnePlace) {
  Rng rng(7);
  std::vector<double> line_x(300), line_y(300, 2.0);
  for (int j = 0; j < 300; ++j) line_x[j] = rng.uniform();
  expect_as_scan(line_x, line_y, rng, 1000, -1, 3);
  expect_as_scan(line_y, line_x, rng, 1000, -1, 3);  // the other axis
  std::vector<double> same_x(50, 0.3), same_y(50, -0.7);
  expect_as_scan(same_x, same_y, rng, 200, -1, 1);
}

TEST(PlaneIndex, NoPointOfABucketComputesADistanceBelowItsBound) {
  Rng rng(8);
  std::vector<double> xs(3000), ys(3000);
  for (size_t j = 0; j < xs.size(); ++j) {
    xs[j] = rng.uniform();
    ys[j] = rng.uniform();
  }
  PlaneIndex index;
  index.build(xs.data(), ys.data(), static_cast<int>(xs.size()), 48);
  int seen = 0;
  for (int q = 0; q < 200; ++q) {
    const double px = -0.5 + 2 * rng.uniform(), py = -0.5 + 2 * rng.uniform();
    for (int b = 0; b < index.buckets(); ++b) {
      const double bound = index.lower_bound(b, px, py);
      double nearest = std::numeric_limits<double>::infinity();
      for (int s = index.begin(b); s < index.end(b); ++s) {
        ASSERT_EQ(index.x(s), xs[index.index(s)]);
        const double tx = px - index.x(s), ty = py - index.y(s);
        nearest = std::min(nearest, tx * tx + ty * ty);
        ++seen;
      }
      ASSERT_LE(bound, nearest);
      if (index.end(b) > index.begin(b)) EXPECT_GT(bound + 1.0, nearest) << "a bound far below its bucket";
    }
  }
  EXPECT_EQ(seen, 200 * 3000) << "every point in one bucket";
}

}  // namespace
}  // namespace qdfleet
