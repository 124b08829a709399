// ctest: qdfleet_emitters
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <vector>

#include "common/rng.h"
#include "master/emitters/novelty_archive.h"
#include "proto/emitters/es_state.pb.h"

namespace qdfleet {
namespace {

Eigen::MatrixXd random_points(int dim, int n, uint64_t key) {
  Rng rng(key);
  Eigen::MatrixXd x(dim, n);
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < dim; ++k) x(k, j) = rng.uniform();
  return x;
}

// The mean distance to the k nearest points, written here from the definition (all
// distances, fully sorted), apart from the archive's own code.
Eigen::VectorXd reference_novelty(const Eigen::MatrixXd& points, const Eigen::MatrixXd& queries, int k) {
  Eigen::VectorXd out(queries.cols());
  for (int j = 0; j < queries.cols(); ++j) {
    std::vector<double> d;
    for (int i = 0; i < points.cols(); ++i) d.push_back((points.col(i) - queries.col(j)).norm());
    std::sort(d.begin(), d.end());
    out[j] = std::accumulate(d.begin(), d.begin() + k, 0.0) / k;
  }
  return out;
}

TEST(NoveltyArchive, KdTreeAndScanAgreeWithTheDefinition) {
  // 2 and 4 go through the k-d tree, 12 through the scan.
  for (int dim : {2, 4, 12}) {
    NoveltyArchive a(3000, dim);
    const Eigen::MatrixXd pts = random_points(dim, 2500, 7 + dim);
    for (int j = 0; j < pts.cols(); ++j) a.add(pts.col(j).data());
    const Eigen::MatrixXd q = random_points(dim, 200, 99);
    const Eigen::VectorXd want = reference_novelty(pts, q, 10);
    EXPECT_LT((a.novelty(q, 10) - want).cwiseAbs().maxCoeff(), 1e-12) << "dim " << dim;
    EXPECT_LT((a.novelty_brute_force(q, 10) - want).cwiseAbs().maxCoeff(), 1e-12) << "dim " << dim;
  }
}

TEST(NoveltyArchive, MeanDistanceToKNearestOnAHandMadeSet) {
  NoveltyArchive a(10, 1);
  for (double x : {0.0, 1.0, 3.0, 10.0}) a.add(&x);
  Eigen::MatrixXd q(1, 1);
  q << 0.5;
  EXPECT_DOUBLE_EQ(a.novelty(q, 2)[0], 0.5);              // 0.5 and 0.5
  EXPECT_DOUBLE_EQ(a.novelty(q, 3)[0], (0.5 + 0.5 + 2.5) / 3);
  EXPECT_DOUBLE_EQ(a.novelty(q, 100)[0], (0.5 + 0.5 + 2.5 + 9.5) / 4);  // k clipped to size
  NoveltyArchive empty(4, 1);
  EXPECT_EQ(empty.novelty(q, 3)[0], 0.0);
}

TEST(NoveltyArchive, FifoReplacesTheOldestEntry) {
  NoveltyArchive a(3, 1);
  for (double x : {1.0, 2.0, 3.0, 4.0}) a.add(&x);  // 1 is pushed out
  EXPECT_EQ(a.size(), 3);
  Eigen::MatrixXd q(1, 1);
  q << 1.0;
  EXPECT_DOUBLE_EQ(a.novelty(q, 1)[0], 1.0);  // nearest is now 2
  const double five = 5.0;
  a.add(&five);  // 2 goes
  EXPECT_DOUBLE_EQ(a.novelty(q, 1)[0], 2.0);
  EXPECT_EQ(a.next_slot(), 2);
}

}  // namespace
}  // namespace qdfleet

namespace qdfleet {
namespace {

TEST(NoveltyArchive, GrowableKeepsEverythingAndStateRoundTrips) {
  NoveltyArchive all(2, 2, /*growable=*/true);
  for (int i = 0; i < 9; ++i) {
    const double d[2] = {static_cast<double>(i), 0.0};
    all.add(d);
  }
  EXPECT_EQ(all.size(), 9);
  EXPECT_GE(all.capacity(), 9);
  checkpoint::NoveltyState s;
  all.save(&s);
  NoveltyArchive back(2, 2, true);
  back.load(s);
  Eigen::MatrixXd q(2, 1);
  q << 4.2, 0;
  EXPECT_DOUBLE_EQ(back.novelty(q, 3)[0], all.novelty(q, 3)[0]);
  EXPECT_EQ(back.size(), 9);
  // A FIFO state does not load into an archive of another capacity or kind.
  NoveltyArchive fifo(5, 2);
  EXPECT_THROW(fifo.load(s), std::exception);
}

}  // namespace
}  // namespace qdfleet
