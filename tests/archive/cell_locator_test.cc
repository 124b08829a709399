#include "master/archive/cell_locator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {
namespace {

constexpr uint64_t kSeed = 77;

Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(values.size());
  int k = 0;
  for (double x : values) v[k++] = x;
  return v;
}

// Index of the nearest column (squared Euclidean, lowest index on ties), the definition
// both locators must agree with.
int brute_force_nearest(const Eigen::MatrixXd& centres, const Eigen::VectorXd& d) {
  int best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int c = 0; c < centres.cols(); ++c) {
    const double d2 = (centres.col(c) - d).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = c;
    }
  }
  return best;
}

// ---- Grid

TEST(GridLocatorTest, CentresOfTwoByTwoGridInSpecOrder) {
  GridLocator grid({2, 2}, vec({0, 0}), vec({1, 1}));
  ASSERT_EQ(grid.cells(), 4);
  ASSERT_EQ(grid.descriptor_dim(), 2);
  Eigen::MatrixXd expected(2, 4);
  expected << .25, .75, .25, .75,  //
      .25, .25, .75, .75;
  EXPECT_TRUE(grid.centroids().isApprox(expected, 1e-15)) << grid.centroids();
}

TEST(GridLocatorTest, LocateMapsToContainingCell) {
  GridLocator grid({2, 2}, vec({0, 0}), vec({1, 1}));
  const double a[] = {0.1, 0.1}, b[] = {0.9, 0.2}, c[] = {0.3, 0.6}, d[] = {0.99, 0.99};
  EXPECT_EQ(grid.locate(a), 0);
  EXPECT_EQ(grid.locate(b), 1);
  EXPECT_EQ(grid.locate(c), 2);
  EXPECT_EQ(grid.locate(d), 3);
}

TEST(GridLocatorTest, OutOfBoundsClampsToBorderCells) {
  GridLocator grid({4, 3}, vec({-1, 10}), vec({1, 13}));
  const double below[] = {-5, 0}, above[] = {7, 100}, corner_low[] = {-1, 10},
               corner_high[] = {1, 13}, mixed[] = {-3, 11.5};
  EXPECT_EQ(grid.locate(below), 0);
  EXPECT_EQ(grid.locate(above), 11);
  EXPECT_EQ(grid.locate(corner_low), 0);
  EXPECT_EQ(grid.locate(corner_high), 11);
  EXPECT_EQ(grid.locate(mixed), 0 + 4 * 1);
}

TEST(GridLocatorTest, BoundaryTiesGoToTheLowerIndex) {
  GridLocator grid({2, 2}, vec({0, 0}), vec({1, 1}));
  const double centre[] = {0.5, 0.5}, x_tie[] = {0.5, 0.75}, y_tie[] = {0.75, 0.5};
  EXPECT_EQ(grid.locate(centre), 0);
  EXPECT_EQ(grid.locate(x_tie), 2);
  EXPECT_EQ(grid.locate(y_tie), 1);
  GridLocator wide({4}, vec({0}), vec({1}));
  for (int k = 1; k < 4; ++k) {
    const double boundary[] = {k / 4.0};
    EXPECT_EQ(wide.locate(boundary), k - 1) << "boundary " << k;
  }
}

TEST(GridLocatorTest, ThreeDimensionalIndexHasFirstDimensionFastest) {
  GridLocator grid({2, 3, 4}, vec({0, 0, 0}), vec({2, 3, 4}));
  ASSERT_EQ(grid.cells(), 24);
  for (int k = 0; k < 4; ++k) {
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 2; ++i) {
        const double d[] = {i + 0.3, j + 0.6, k + 0.1};
        const int index = i + 2 * (j + 3 * k);
        EXPECT_EQ(grid.locate(d), index);
        EXPECT_TRUE(grid.centroids().col(index).isApprox(vec({i + 0.5, j + 0.5, k + 0.5})));
      }
    }
  }
}

TEST(GridLocatorTest, LocateIsTheNearestCentre) {
  GridLocator grid({7, 5, 3}, vec({-2, 0, 1}), vec({3, 1, 4}));
  Rng rng(derive_key(kSeed, 1));
  for (int n = 0; n < 5000; ++n) {
    // Includes points outside the box.
    const Eigen::VectorXd d = vec({-3 + 7 * rng.uniform(), -0.5 + 2 * rng.uniform(),
                                   0.5 + 4 * rng.uniform()});
    ASSERT_EQ(grid.locate(d.data()), brute_force_nearest(grid.centroids(), d)) << d.transpose();
  }
}

TEST(GridLocatorTest, InvalidShapesThrow) {
  EXPECT_THROW(GridLocator({}, vec({}), vec({})), ConfigError);
  EXPECT_THROW(GridLocator({2, 0}, vec({0, 0}), vec({1, 1})), ConfigError);
  EXPECT_THROW(GridLocator({2, 2}, vec({0}), vec({1})), ConfigError);
  EXPECT_THROW(GridLocator({2}, vec({0}), vec({1, 1})), ConfigError);
  EXPECT_THROW(GridLocator({2, 2}, vec({0, 1}), vec({1, 1})), ConfigError);
  EXPECT_THROW(GridLocator({2, 2}, vec({0, 2}), vec({1, 1})), ConfigError);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(GridLocator({2}, vec({nan}), vec({1})), ConfigError);
  // 2^32 cells would overflow the int cell index.
  EXPECT_THROW(GridLocator({65536, 65536}, vec({0, 0}), vec({1, 1})), ConfigError);
}

// ---- CVT

const Eigen::VectorXd kLower2 = vec({-1, 0});
const Eigen::VectorXd kUpper2 = vec({1, 3});

TEST(CvtLocatorTest, SameKeyGivesBitIdenticalCentroids) {
  CvtLocator a(64, 4000, 50, kLower2, kUpper2, kSeed);
  CvtLocator b(64, 4000, 50, kLower2, kUpper2, kSeed);
  ASSERT_EQ(a.cells(), 64);
  ASSERT_EQ(a.descriptor_dim(), 2);
  EXPECT_TRUE((a.centroids().array() == b.centroids().array()).all());
  EXPECT_EQ(a.iterations_run(), b.iterations_run());
}

TEST(CvtLocatorTest, TheThreadCountDoesNotChangeTheCentroids) {
  // 20,000 points: up to 4 threads share the assignments, 2 the centres' gaps.
  const CvtLocator one(300, 20000, 30, kLower2, kUpper2, kSeed, {}, 1);
  for (int threads : {2, 3, 8}) {
    const CvtLocator many(300, 20000, 30, kLower2, kUpper2, kSeed, {}, threads);
    EXPECT_EQ(many.iterations_run(), one.iterations_run()) << threads;
    EXPECT_TRUE((many.centroids().array() == one.centroids().array()).all()) << threads;
  }
}

TEST(CvtLocatorTest, ReportsSeedingAndIterationsWithoutChangingTheCentroids) {
  std::vector<std::string> phases;
  CvtLocator watched(200, 4000, 20, kLower2, kUpper2, kSeed,
                     [&](const std::string& phase) { phases.push_back(phase); });
  CvtLocator quiet(200, 4000, 20, kLower2, kUpper2, kSeed);
  EXPECT_EQ(watched.centroids(), quiet.centroids());
  ASSERT_FALSE(phases.empty());
  EXPECT_EQ(phases.front(), "k-means++ seeding 0%");
  EXPECT_EQ(std::count_if(phases.begin(), phases.end(),
                          [](const std::string& p) { return p.rfind("k-means++ seeding", 0) == 0; }),
            100);
  EXPECT_EQ(std::count_if(phases.begin(), phases.end(),
                          [](const std::string& p) { return p.rfind("k-means iteration", 0) == 0; }),
            watched.iterations_run());
  EXPECT_NE(phases.back().find("of at most 20"), std::string::npos) << phases.back();
}

TEST(CvtLocatorTest, DifferentKeyGivesDifferentCentroids) {
  CvtLocator a(64, 4000, 50, kLower2, kUpper2, kSeed);
  CvtLocator b(64, 4000, 50, kLower2, kUpper2, kSeed + 1);
  EXPECT_FALSE(a.centroids().isApprox(b.centroids(), 1e-6));
}

TEST(CvtLocatorTest, CentroidsAreDistinctAndInsideTheBox) {
  CvtLocator cvt(128, 6000, 30, kLower2, kUpper2, kSeed);
  EXPECT_GE(cvt.iterations_run(), 1);
  EXPECT_LE(cvt.iterations_run(), 30);
  const Eigen::MatrixXd& c = cvt.centroids();
  for (int j = 0; j < c.cols(); ++j) {
    for (int k = 0; k < 2; ++k) {
      EXPECT_GE(c(k, j), kLower2[k]);
      EXPECT_LE(c(k, j), kUpper2[k]);
    }
    for (int other = 0; other < j; ++other) EXPECT_GT((c.col(j) - c.col(other)).norm(), 1e-3);
  }
}

TEST(CvtLocatorTest, OneDimensionalCvtIsEvenlySpaced) {
  // The CVT of an interval under a uniform density is unique: centres at (i + 0.5) / n.
  CvtLocator cvt(4, 20000, 200, vec({0}), vec({1}), kSeed);
  std::vector<double> centres(cvt.centroids().data(), cvt.centroids().data() + 4);
  std::sort(centres.begin(), centres.end());
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(centres[i], (i + 0.5) / 4, 0.01) << "centre " << i;
  EXPECT_LT(cvt.iterations_run(), 200);  // converged: no assignment changed
}

TEST(CvtLocatorTest, LloydIterationsReduceQuantisationError) {
  // Lloyd's iterations never increase the mean squared distance to the nearest centroid;
  // measured on a fresh sample, the k-means++ seeds alone are clearly worse than the CVT.
  const Eigen::VectorXd lower = vec({0, 0}), upper = vec({1, 1});
  CvtLocator seeded(32, 5000, 0, lower, upper, kSeed);
  CvtLocator converged(32, 5000, 100, lower, upper, kSeed);
  EXPECT_EQ(seeded.iterations_run(), 0);
  Rng rng(derive_key(kSeed, 2));
  double error_seeded = 0, error_converged = 0;
  for (int n = 0; n < 20000; ++n) {
    const Eigen::VectorXd d = vec({rng.uniform(), rng.uniform()});
    error_seeded += (seeded.centroids().col(seeded.locate(d.data())) - d).squaredNorm();
    error_converged += (converged.centroids().col(converged.locate(d.data())) - d).squaredNorm();
  }
  EXPECT_LT(error_converged, 0.9 * error_seeded)
      << "converged " << error_converged << " seeded " << error_seeded;
}

TEST(CvtLocatorTest, LocateIsTheBruteForceNearest) {
  for (int dim : {1, 2, 3, 5}) {
    const Eigen::VectorXd lower = Eigen::VectorXd::Constant(dim, -30);
    const Eigen::VectorXd upper = Eigen::VectorXd::Constant(dim, 30);
    // 100 cells: one full block of the search plus a partial one.
    CvtLocator cvt(100, 3000, 20, lower, upper, derive_key(kSeed, dim));
    Rng rng(derive_key(kSeed, 3, dim));
    Eigen::VectorXd d(dim);
    for (int n = 0; n < 3000; ++n) {
      for (int k = 0; k < dim; ++k) d[k] = -40 + 80 * rng.uniform();
      ASSERT_EQ(cvt.locate(d.data()), brute_force_nearest(cvt.centroids(), d))
          << "dim " << dim << " point " << d.transpose();
    }
  }
}

// 2-D CVTs of 64 cells or more locate among a bucket's candidates: the brute-force nearest
// for points inside and far outside the buckets, with exact ties (duplicate centroids, points
// equidistant from 2 or 4 of a regular grid's) going to the lower index.
TEST(CvtLocatorTest, BucketedLocateIsTheBruteForceNearestTiesIncluded) {
  for (int cells : {64, 300, 1024}) {
    CvtLocator cvt(cells, std::max(2000, 4 * cells), 20, kLower2, kUpper2, derive_key(kSeed, 11, cells));
    Rng rng(derive_key(kSeed, 12, cells));
    Eigen::VectorXd d(2);
    for (int n = 0; n < 20000; ++n) {
      const double scale = n % 10 == 0 ? 100 : 3;  // a tenth far beyond the buckets
      d << scale * (2 * rng.uniform() - 1), scale * (2 * rng.uniform() - 1);
      ASSERT_EQ(cvt.locate(d.data()), brute_force_nearest(cvt.centroids(), d)) << cells << ": " << d.transpose();
    }
  }
  // An 8 x 8 grid of centroids at integer points, then copies of its first 16.
  Eigen::MatrixXd centres(2, 80);
  for (int j = 0; j < 64; ++j) centres.col(j) << j % 8, j / 8;
  for (int j = 64; j < 80; ++j) centres.col(j) = centres.col(j - 64);
  CvtLocator ties(centres);
  Eigen::VectorXd d(2);
  for (int i = -4; i <= 20; ++i)
    for (int k = -4; k <= 20; ++k) {  // every half-integer point: on cell edges and corners
      d << 0.5 * i, 0.5 * k;
      ASSERT_EQ(ties.locate(d.data()), brute_force_nearest(centres, d)) << d.transpose();
    }
  const double corner[] = {0.5, 0.5};
  EXPECT_EQ(ties.locate(corner), 0);  // as near to 0, 1, 8 and 9
}

TEST(CvtLocatorTest, StoredCentroidsRoundTrip) {
  CvtLocator built(50, 2000, 20, kLower2, kUpper2, kSeed);
  CvtLocator restored(built.centroids());
  EXPECT_TRUE((restored.centroids().array() == built.centroids().array()).all());
  Rng rng(derive_key(kSeed, 4));
  for (int n = 0; n < 1000; ++n) {
    const double d[] = {-1 + 2 * rng.uniform(), 3 * rng.uniform()};
    ASSERT_EQ(restored.locate(d), built.locate(d));
  }
}

TEST(CvtLocatorTest, ExactTiesGoToTheLowerIndex) {
  Eigen::MatrixXd centres(2, 3);
  centres << 1, 0, 1,  //
      0, 0, 0;
  CvtLocator cvt(centres);
  const double near_duplicate[] = {0.9, 0.1}, midpoint[] = {0.5, 0}, left[] = {0.4, 0};
  EXPECT_EQ(cvt.locate(near_duplicate), 0);  // columns 0 and 2 coincide
  EXPECT_EQ(cvt.locate(midpoint), 0);        // equidistant from columns 0 and 1
  EXPECT_EQ(cvt.locate(left), 1);

  // The same across the search's block boundaries: 200 copies of one centre.
  Eigen::MatrixXd copies = Eigen::MatrixXd::Constant(1, 200, 2.0);
  copies(0, 150) = 5.0;
  CvtLocator many(copies);
  const double x[] = {2.1}, y[] = {4.0};
  EXPECT_EQ(many.locate(x), 0);
  EXPECT_EQ(many.locate(y), 150);
}

TEST(CvtLocatorTest, InvalidArgumentsThrow) {
  EXPECT_THROW(CvtLocator(0, 100, 10, kLower2, kUpper2, kSeed), ConfigError);
  EXPECT_THROW(CvtLocator(10, 9, 10, kLower2, kUpper2, kSeed), ConfigError);
  EXPECT_THROW(CvtLocator(10, 100, -1, kLower2, kUpper2, kSeed), ConfigError);
  EXPECT_THROW(CvtLocator(10, 100, 10, vec({0, 0}), vec({1, 0}), kSeed), ConfigError);
  EXPECT_THROW(CvtLocator(10, 100, 10, vec({0, 0}), vec({1}), kSeed), ConfigError);
  EXPECT_THROW(CvtLocator(10, 100, 10, vec({}), vec({}), kSeed), ConfigError);
  EXPECT_THROW(CvtLocator(Eigen::MatrixXd(2, 0)), ConfigError);
  EXPECT_THROW(CvtLocator(Eigen::MatrixXd(0, 3)), ConfigError);
  Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(2, 2);
  bad(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(CvtLocator{bad}, ConfigError);
}

}  // namespace
}  // namespace qdfleet
