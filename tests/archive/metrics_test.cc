#include "master/archive/metrics.h"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace qdfleet {
namespace {

Archive make_archive() {
  auto grid = std::make_shared<GridLocator>(std::vector<uint32_t>{2, 2}, Eigen::Vector2d(0, 0),
                                            Eigen::Vector2d(1, 1));
  return Archive(grid, 2);
}

TEST(MetricsTest, EmptyArchive) {
  const Metrics m = compute_metrics(make_archive(), 10.0);
  EXPECT_EQ(m.filled, 0);
  EXPECT_EQ(m.coverage, 0.0);
  EXPECT_EQ(m.qd_score, 0.0);
  EXPECT_EQ(m.max_fitness, -std::numeric_limits<double>::infinity());
}

TEST(MetricsTest, HandMadeArchive) {
  Archive archive = make_archive();
  const float genotype[] = {0, 0};
  const double d0[] = {.25, .25}, d2[] = {.25, .75}, d3[] = {.75, .75};
  archive.restore_cell(0, -0.5, d0, genotype);
  archive.restore_cell(2, -0.25, d2, genotype);
  archive.restore_cell(3, -1.0, d3, genotype);

  const Metrics m = compute_metrics(archive, 1.0);
  EXPECT_EQ(m.filled, 3);
  EXPECT_DOUBLE_EQ(m.coverage, 75.0);
  // (1 - 0.5) + (1 - 0.25) + (1 - 1) = 1.25; the empty cell adds nothing.
  EXPECT_DOUBLE_EQ(m.qd_score, 1.25);
  EXPECT_EQ(m.max_fitness, -0.25);

  const Metrics no_offset = compute_metrics(archive, 0.0);
  EXPECT_DOUBLE_EQ(no_offset.qd_score, -1.75);
  EXPECT_DOUBLE_EQ(no_offset.coverage, 75.0);
}

TEST(MetricsTest, FullArchiveHasFullCoverage) {
  Archive archive = make_archive();
  const float genotype[] = {0, 0};
  const double d[] = {0, 0};
  for (int cell = 0; cell < 4; ++cell) archive.restore_cell(cell, cell, d, genotype);
  const Metrics m = compute_metrics(archive, 0.5);
  EXPECT_DOUBLE_EQ(m.coverage, 100.0);
  EXPECT_DOUBLE_EQ(m.qd_score, 0 + 1 + 2 + 3 + 4 * 0.5);
  EXPECT_EQ(m.max_fitness, 3.0);
}

}  // namespace
}  // namespace qdfleet
