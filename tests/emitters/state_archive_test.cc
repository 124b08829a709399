// QD-PG's state archive: QDax's insertion rules (threshold against the archive before the
// batch and against the batch's kept descriptors, first in first out) and its novelty.
// ctest: qdfleet_emitters
#include "master/emitters/state_archive.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "common/rng.h"

namespace qdfleet {
namespace {

Eigen::MatrixXf points(std::initializer_list<std::pair<float, float>> xy) {
  Eigen::MatrixXf m(2, static_cast<int>(xy.size()));
  int j = 0;
  for (const auto& [x, y] : xy) m.col(j++) << x, y;
  return m;
}

StateArchiveSettings settings(int64_t max_size = 100, int neighbours = 2) {
  StateArchiveSettings s;
  s.acceptance_threshold = 0.1;
  s.max_size = max_size;
  s.neighbours = neighbours;
  s.scaling_ratio = 1.0;
  return s;
}

TEST(StateArchive, KeepsADescriptorOnlyFartherThanTheThresholdFromEveryKeptOne) {
  StateArchive a(2, settings());
  a.insert(points({{0, 0}, {0.05f, 0}, {0.2f, 0}, {0.25f, 0.05f}, {0, 0.1f}}));
  // (0.05, 0) is within 0.1 of (0, 0), kept just before it in the batch; (0.25, 0.05) of
  // (0.2, 0); (0, 0.1) is exactly 0.1 away: not farther, not kept.
  ASSERT_EQ(a.size(), 2);
  EXPECT_EQ(a.data().col(0), Eigen::Vector2f(0, 0));
  EXPECT_EQ(a.data().col(1), Eigen::Vector2f(0.2f, 0));
  a.insert(points({{0.15f, 0.3f}, {0.21f, 0}, {1, 1}}));  // (0.21, 0) is near a held one
  ASSERT_EQ(a.size(), 4);
  EXPECT_EQ(a.data().col(2), Eigen::Vector2f(0.15f, 0.3f));
  EXPECT_EQ(a.data().col(3), Eigen::Vector2f(1, 1));
}

TEST(StateArchive, FirstInFirstOutOnceFull) {
  StateArchive a(2, settings(3));
  a.insert(points({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}}));
  ASSERT_EQ(a.size(), 3);
  EXPECT_EQ(a.kept(), 5);
  EXPECT_EQ(a.data().col(0), Eigen::Vector2f(3, 0));
  EXPECT_EQ(a.data().col(1), Eigen::Vector2f(4, 0));
  EXPECT_EQ(a.data().col(2), Eigen::Vector2f(2, 0));
  // The test is against the archive before the batch: (0, 0) was overwritten before this
  // batch, so it is new again; (3, 0) is held.
  a.insert(points({{0, 0}, {3, 0}}));
  EXPECT_EQ(a.kept(), 6);
  EXPECT_EQ(a.data().col(2), Eigen::Vector2f(0, 0));
}

TEST(StateArchive, NoveltyIsTheMeanSquaredDistanceToTheNearestNeighbours) {
  StateArchive a(2, settings(100, 2));
  EXPECT_EQ(a.novelty(points({{5, 5}}))[0], 0.0f);  // empty: no reward
  a.insert(points({{0, 0}, {1, 0}, {0, 3}}));
  const Eigen::VectorXf n = a.novelty(points({{0, 0}, {0.5f, 0}, {0, 2}}));
  EXPECT_FLOAT_EQ(n[0], (0 + 1) / 2.0f);        // itself and (1, 0)
  EXPECT_FLOAT_EQ(n[1], (0.25f + 0.25f) / 2.0f);
  EXPECT_FLOAT_EQ(n[2], (1 + 4) / 2.0f);        // (0, 3) and (0, 0)
  StateArchiveSettings s = settings(100, 5);
  s.scaling_ratio = 2.0;
  StateArchive few(2, s);  // fewer held than neighbours: the mean over those held
  few.insert(points({{0, 0}, {2, 0}}));
  EXPECT_FLOAT_EQ(few.novelty(points({{1, 0}}))[0], 2.0f * (1 + 1) / 2.0f);
}

TEST(StateArchive, EveryContactPatternScoresTheSameOnceAllAreHeld) {
  // Feet contacts are hypercube corners: with five neighbours, each of Ant's 16 patterns
  // scores (0 + 4 * 1) / 5 and each of Walker2d's 4 scores (0 + 1 + 1 + 2) / 4.
  for (const auto& [dim, expected] : {std::pair<int, float>{4, 0.8f}, {2, 1.0f}}) {
    const int corners = 1 << dim;
    Eigen::MatrixXf all(dim, corners);
    for (int c = 0; c < corners; ++c)
      for (int k = 0; k < dim; ++k) all(k, c) = static_cast<float>((c >> k) & 1);
    StateArchive a(dim, settings(100, 5));
    a.insert(all);
    ASSERT_EQ(a.size(), corners);
    const Eigen::VectorXf n = a.novelty(all);
    for (int c = 0; c < corners; ++c) EXPECT_FLOAT_EQ(n[c], expected) << dim;
  }
}

TEST(StateArchive, TheTreeKeepsAndScoresAsTheScanDoes) {
  // Walks of 2-D positions (consecutive states close, as an episode's are) and 4-D contact
  // patterns, in batches that overflow the archive: the same descriptors kept, in the same
  // slots, and the same novelty to float rounding.
  for (const int dim : {2, 4}) {
    StateArchive tree(dim, settings(700, 5)), scan(dim, settings(700, 5));
    Rng rng(static_cast<uint64_t>(dim));
    for (int batch = 0; batch < 6; ++batch) {
      Eigen::MatrixXf x(dim, 400);
      Eigen::VectorXf at = Eigen::VectorXf::Zero(dim);
      for (int j = 0; j < 400; ++j) {
        for (int k = 0; k < dim; ++k)
          at[k] = dim == 2 ? at[k] + static_cast<float>(0.2 * rng.uniform() - 0.1) * 3
                           : static_cast<float>(rng.uniform() < 0.5);
        x.col(j) = at;
      }
      tree.insert(x);
      scan.insert_brute_force(x);
      ASSERT_EQ(tree.kept(), scan.kept()) << dim;
      ASSERT_EQ(tree.data(), scan.data()) << dim;
      const Eigen::MatrixXf q = Eigen::MatrixXf::NullaryExpr(dim, 50, [&] { return static_cast<float>(4 * rng.uniform() - 2); });
      const Eigen::VectorXf a = tree.novelty(q), b = scan.novelty_brute_force(q);
      for (int j = 0; j < 50; ++j) EXPECT_NEAR(a[j], b[j], 1e-5f * (1 + b[j])) << dim;
    }
    if (dim == 2) {
      EXPECT_GT(tree.kept(), 700) << "the walks should overflow the archive";
    } else {
      EXPECT_EQ(tree.size(), 16);  // every contact pattern, once
    }
  }
}

TEST(StateArchive, SavesAndLoadsExactlyAndRefusesAnotherShape) {
  StateArchive a(2, settings(3));
  a.insert(points({{0, 0}, {1, 0}, {2, 0}, {3, 0}}));
  StateArchive b(2, settings(3));
  b.load(a.save());
  EXPECT_EQ(b.save(), a.save());
  const StateArchive copy = a;  // a copy scores with its own tree
  EXPECT_EQ(copy.novelty(points({{0.5f, 0}})), a.novelty(points({{0.5f, 0}})));
  EXPECT_EQ(b.novelty(points({{1.5f, 0}})), a.novelty(points({{1.5f, 0}})));
  StateArchive other(2, settings(4));
  EXPECT_THROW(other.load(a.save()), std::runtime_error);
  StateArchive three(3, settings(3));
  EXPECT_THROW(three.load(a.save()), std::runtime_error);
  std::string cut = a.save();
  cut.pop_back();
  EXPECT_THROW(b.load(cut), std::runtime_error);
  EXPECT_THROW(a.insert(Eigen::MatrixXf::Zero(3, 1)), std::invalid_argument);
  EXPECT_THROW(StateArchive(0, settings()), std::invalid_argument);
}

}  // namespace
}  // namespace qdfleet
