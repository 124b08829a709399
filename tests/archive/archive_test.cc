#include "master/archive/archive.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "common/rng.h"

namespace qdfleet {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr uint64_t kSeed = 4242;

std::shared_ptr<const CellLocator> unit_grid(uint32_t n) {
  return std::make_shared<GridLocator>(std::vector<uint32_t>{n, n}, Eigen::Vector2d(0, 0),
                                       Eigen::Vector2d(1, 1));
}

// Builds batches one candidate at a time; the genotype records the candidate's id.
class BatchBuilder {
 public:
  explicit BatchBuilder(int genotype_dim = 3) : genotype_dim_(genotype_dim) {}
  BatchBuilder& add(double x, double y, double fitness, float id = 0, bool valid = true) {
    xs_.push_back(x);
    ys_.push_back(y);
    fitness_.push_back(fitness);
    ids_.push_back(id);
    valid_.push_back(valid ? 1 : 0);
    return *this;
  }
  EvaluatedBatch build() const {
    const int n = static_cast<int>(fitness_.size());
    EvaluatedBatch b;
    b.genotypes = Eigen::MatrixXf::Zero(genotype_dim_, n);
    b.fitness.resize(n);
    b.descriptors.resize(2, n);
    for (int i = 0; i < n; ++i) {
      b.genotypes.col(i).setConstant(ids_[i]);
      b.fitness[i] = fitness_[i];
      b.descriptors(0, i) = xs_[i];
      b.descriptors(1, i) = ys_[i];
    }
    b.valid = valid_;
    return b;
  }

 private:
  int genotype_dim_;
  std::vector<double> xs_, ys_, fitness_;
  std::vector<float> ids_;
  std::vector<uint8_t> valid_;
};

EvaluatedBatch permuted(const EvaluatedBatch& b, const std::vector<int>& order) {
  EvaluatedBatch p = b;
  for (int i = 0; i < b.size(); ++i) {
    p.genotypes.col(i) = b.genotypes.col(order[i]);
    p.fitness[i] = b.fitness[order[i]];
    p.descriptors.col(i) = b.descriptors.col(order[i]);
    p.valid[i] = b.valid[order[i]];
  }
  return p;
}

// A batch of n random candidates with distinct fitness, some invalid.
EvaluatedBatch random_batch(int n, int genotype_dim, uint64_t key) {
  Rng rng(key);
  BatchBuilder builder(genotype_dim);
  for (int i = 0; i < n; ++i) {
    const double x = rng.uniform(), y = rng.uniform();
    builder.add(x, y, rng.uniform() + 1e-9 * i, static_cast<float>(i), rng.index(10) != 0);
  }
  return builder.build();
}

void expect_same_archive(const Archive& a, const Archive& b) {
  EXPECT_EQ(a.filled_cells(), b.filled_cells());
  EXPECT_TRUE((a.fitness().array() == b.fitness().array()).all());
  EXPECT_TRUE((a.descriptors().array() == b.descriptors().array()).all());
  EXPECT_TRUE((a.genotypes().array() == b.genotypes().array()).all());
}

TEST(ArchiveTest, StartsEmpty) {
  Archive archive(unit_grid(3), 4);
  EXPECT_EQ(archive.cells(), 9);
  EXPECT_EQ(archive.genotype_dim(), 4);
  EXPECT_EQ(archive.descriptor_dim(), 2);
  EXPECT_EQ(archive.filled(), 0);
  EXPECT_TRUE(archive.filled_cells().empty());
  EXPECT_TRUE((archive.fitness().array() == -kInf).all());
}

TEST(ArchiveTest, SpecReferenceCheck) {
  Archive archive(unit_grid(2), 3);
  const InsertStats stats = archive.add(BatchBuilder().add(.1, .1, 0).add(.9, .9, 0).build());
  EXPECT_EQ(archive.filled_cells(), (std::vector<int>{0, 3}));
  ASSERT_EQ(archive.fitness().size(), 4);
  EXPECT_EQ(archive.fitness()[0], 0.0);
  EXPECT_EQ(archive.fitness()[1], -kInf);
  EXPECT_EQ(archive.fitness()[2], -kInf);
  EXPECT_EQ(archive.fitness()[3], 0.0);
  EXPECT_EQ(stats.added_new_cell, 2);
  EXPECT_EQ(archive.descriptors().col(3), Eigen::Vector2d(.9, .9));
}

TEST(ArchiveTest, KeepsOnlyTheBestCandidateOfACell) {
  Archive archive(unit_grid(2), 3);
  const InsertStats stats = archive.add(BatchBuilder()
                                            .add(.1, .1, 1.0, 10)
                                            .add(.2, .3, 5.0, 11)
                                            .add(.4, .2, 3.0, 12)
                                            .add(.8, .8, -1.0, 13)
                                            .build());
  EXPECT_EQ(archive.filled(), 2);
  EXPECT_EQ(archive.fitness()[0], 5.0);
  EXPECT_EQ(archive.genotypes()(0, 0), 11.0f);
  EXPECT_EQ(archive.descriptors().col(0), Eigen::Vector2d(.2, .3));
  EXPECT_EQ(archive.genotypes()(2, 3), 13.0f);
  EXPECT_EQ(stats.offered, 4);
  EXPECT_EQ(stats.added_new_cell, 2);
  EXPECT_EQ(stats.improved, 0);
  EXPECT_EQ(stats.inserted(), 2);
}

TEST(ArchiveTest, EqualFitnessInOneBatchKeepsTheLowestBatchIndex) {
  Archive archive(unit_grid(2), 3);
  archive.add(BatchBuilder().add(.1, .1, 2.0, 1).add(.2, .2, 2.0, 2).add(.3, .3, 2.0, 3).build());
  EXPECT_EQ(archive.genotypes()(0, 0), 1.0f);
}

TEST(ArchiveTest, ReplacesOnlyWhenStrictlyBetter) {
  Archive archive(unit_grid(2), 3);
  archive.add(BatchBuilder().add(.1, .1, 1.0, 1).build());

  InsertStats equal = archive.add(BatchBuilder().add(.2, .2, 1.0, 2).build());
  EXPECT_EQ(equal.inserted(), 0);
  EXPECT_EQ(archive.genotypes()(0, 0), 1.0f);

  InsertStats worse = archive.add(BatchBuilder().add(.2, .2, 0.5, 3).build());
  EXPECT_EQ(worse.inserted(), 0);
  EXPECT_EQ(archive.genotypes()(0, 0), 1.0f);

  InsertStats better = archive.add(BatchBuilder().add(.3, .2, 1.5, 4).build());
  EXPECT_EQ(better.improved, 1);
  EXPECT_EQ(better.added_new_cell, 0);
  EXPECT_EQ(archive.genotypes()(0, 0), 4.0f);
  EXPECT_EQ(archive.fitness()[0], 1.5);
  EXPECT_EQ(archive.descriptors().col(0), Eigen::Vector2d(.3, .2));
  EXPECT_EQ(archive.filled(), 1);
}

TEST(ArchiveTest, InvalidAndNonFiniteCandidatesNeverEnter) {
  Archive archive(unit_grid(2), 3);
  const InsertStats stats = archive.add(BatchBuilder()
                                            .add(.1, .1, 100.0, 1, /*valid=*/false)
                                            .add(.9, .1, kNaN, 2)
                                            .add(.1, .9, kInf, 3)
                                            .add(.9, .9, -kInf, 4)
                                            .add(kNaN, .1, 1.0, 5)
                                            .add(.1, kInf, 1.0, 6)
                                            .add(.2, .2, 0.0, 7)  // the only good one
                                            .build());
  EXPECT_EQ(stats.offered, 7);
  EXPECT_EQ(stats.rejected_invalid, 6);
  EXPECT_EQ(stats.added_new_cell, 1);
  EXPECT_EQ(archive.filled_cells(), (std::vector<int>{0}));
  // The invalid candidate with the high fitness did not shadow the valid one.
  EXPECT_EQ(archive.fitness()[0], 0.0);
  EXPECT_EQ(archive.genotypes()(0, 0), 7.0f);
}

TEST(ArchiveTest, InsertionIsIndependentOfBatchOrder) {
  auto grid = unit_grid(10);
  const EvaluatedBatch first = random_batch(300, 5, derive_key(kSeed, 1));
  const EvaluatedBatch second = random_batch(300, 5, derive_key(kSeed, 2));

  Archive reference(grid, 5);
  reference.add(first);
  reference.add(second);

  std::vector<int> order(300);
  std::iota(order.begin(), order.end(), 0);
  Rng shuffle(derive_key(kSeed, 3));
  for (int trial = 0; trial < 3; ++trial) {
    for (int i = 299; i > 0; --i) std::swap(order[i], order[shuffle.index(i + 1)]);
    Archive archive(grid, 5);
    archive.add(permuted(first, order));
    archive.add(permuted(second, order));
    expect_same_archive(archive, reference);
    // The filled list is order-independent too, so selection draws the same cells.
    Rng a(derive_key(kSeed, 4)), b(derive_key(kSeed, 4));
    EXPECT_EQ(archive.sample_cells(50, a), reference.sample_cells(50, b));
  }
}

TEST(ArchiveTest, StatsCountEveryOutcome) {
  Archive archive(unit_grid(2), 3);
  archive.add(BatchBuilder().add(.1, .1, 1.0).add(.9, .1, 1.0).build());
  const InsertStats stats = archive.add(BatchBuilder()
                                            .add(.1, .1, 2.0)     // improves cell 0
                                            .add(.2, .2, 3.0)     // better, same cell
                                            .add(.9, .1, 0.5)     // worse than cell 1
                                            .add(.1, .9, 0.0)     // new cell 2
                                            .add(.9, .9, 0.0, 0, false)  // invalid
                                            .build());
  EXPECT_EQ(stats.offered, 5);
  EXPECT_EQ(stats.rejected_invalid, 1);
  EXPECT_EQ(stats.added_new_cell, 1);
  EXPECT_EQ(stats.improved, 1);
  EXPECT_EQ(stats.inserted(), 2);
  EXPECT_EQ(archive.fitness()[0], 3.0);
  EXPECT_EQ(archive.fitness()[1], 1.0);
  EXPECT_EQ(archive.filled(), 3);
}

TEST(ArchiveTest, EmptyBatchChangesNothing) {
  Archive archive(unit_grid(2), 3);
  const InsertStats stats = archive.add(BatchBuilder().build());
  EXPECT_EQ(stats.offered, 0);
  EXPECT_EQ(archive.filled(), 0);
}

TEST(ArchiveTest, SampleCellsReturnsFilledCellsUniformly) {
  Archive archive(unit_grid(10), 2);
  // Fill four cells: 0, 9, 55, 99.
  archive.add(
      BatchBuilder(2).add(.05, .05, 0).add(.95, .05, 0).add(.55, .55, 0).add(.95, .95, 0).build());
  ASSERT_EQ(archive.filled_cells(), (std::vector<int>{0, 9, 55, 99}));
  Rng rng(derive_key(kSeed, 5));
  const std::vector<int> cells = archive.sample_cells(40000, rng);
  ASSERT_EQ(cells.size(), 40000u);
  std::vector<int> counts(100, 0);
  for (int c : cells) {
    ASSERT_TRUE(archive.is_filled(c)) << c;
    ++counts[c];
  }
  for (int c : {0, 9, 55, 99}) EXPECT_NEAR(counts[c], 10000, 400) << "cell " << c;  // 5 sd
  // Same Rng state, same draws.
  Rng again(derive_key(kSeed, 5));
  EXPECT_EQ(archive.sample_cells(40000, again), cells);
  EXPECT_TRUE(archive.sample_cells(0, again).empty());
}

TEST(ArchiveTest, SampleCellsOnEmptyArchiveThrows) {
  Archive archive(unit_grid(2), 3);
  Rng rng(kSeed);
  EXPECT_THROW(archive.sample_cells(1, rng), std::invalid_argument);
}

TEST(ArchiveTest, FilledCellsAreAscending) {
  Archive archive(unit_grid(10), 2);
  archive.add(BatchBuilder(2).add(.95, .95, 0).add(.05, .05, 0).build());
  archive.add(BatchBuilder(2).add(.55, .55, 0).add(.15, .05, 0).build());
  EXPECT_EQ(archive.filled_cells(), (std::vector<int>{0, 1, 55, 99}));
  EXPECT_EQ(archive.filled(), 4);
}

TEST(ArchiveTest, ShapeMismatchThrowsAndLeavesArchiveUntouched) {
  Archive archive(unit_grid(2), 3);
  EvaluatedBatch good = BatchBuilder(3).add(.1, .1, 1).add(.9, .9, 1).build();

  EvaluatedBatch wrong_genotype = BatchBuilder(4).add(.1, .1, 1).add(.9, .9, 1).build();
  EXPECT_THROW(archive.add(wrong_genotype), std::invalid_argument);

  EvaluatedBatch short_valid = good;
  short_valid.valid.pop_back();
  EXPECT_THROW(archive.add(short_valid), std::invalid_argument);

  EvaluatedBatch wrong_descriptor = good;
  wrong_descriptor.descriptors = Eigen::MatrixXd::Zero(3, 2);
  EXPECT_THROW(archive.add(wrong_descriptor), std::invalid_argument);

  EvaluatedBatch wrong_count = good;
  wrong_count.genotypes = Eigen::MatrixXf::Zero(3, 1);
  EXPECT_THROW(archive.add(wrong_count), std::invalid_argument);

  EXPECT_EQ(archive.filled(), 0);
  EXPECT_EQ(archive.add(good).added_new_cell, 2);
}

TEST(ArchiveTest, ConstructorRejectsBadArguments) {
  EXPECT_THROW(Archive(nullptr, 3), std::invalid_argument);
  EXPECT_THROW(Archive(unit_grid(2), 0), std::invalid_argument);
}

TEST(ArchiveTest, RestoreCellFillsOneElite) {
  Archive archive(unit_grid(2), 3);
  const double descriptor[] = {.8, .2};
  const float genotype[] = {1, 2, 3};
  archive.restore_cell(1, -0.25, descriptor, genotype);
  archive.restore_cell(1, -0.5, descriptor, genotype);  // overwrites, no duplicate entry
  EXPECT_EQ(archive.filled_cells(), (std::vector<int>{1}));
  EXPECT_EQ(archive.fitness()[1], -0.5);
  EXPECT_EQ(archive.descriptors().col(1), Eigen::Vector2d(.8, .2));
  EXPECT_EQ(archive.genotypes().col(1), Eigen::Vector3f(1, 2, 3));
  // A restored elite competes like any other.
  EXPECT_EQ(archive.add(BatchBuilder().add(.9, .1, -0.5).build()).inserted(), 0);
  EXPECT_EQ(archive.add(BatchBuilder().add(.9, .1, -0.4).build()).improved, 1);

  EXPECT_THROW(archive.restore_cell(-1, 0, descriptor, genotype), std::invalid_argument);
  EXPECT_THROW(archive.restore_cell(4, 0, descriptor, genotype), std::invalid_argument);
  EXPECT_THROW(archive.restore_cell(0, 0, nullptr, genotype), std::invalid_argument);
  EXPECT_THROW(archive.restore_cell(0, kNaN, descriptor, genotype), std::invalid_argument);
}

TEST(ArchiveTest, WorksWithACvtLocator) {
  auto cvt = std::make_shared<CvtLocator>(32, 2000, 20, Eigen::Vector2d(0, 0),
                                          Eigen::Vector2d(1, 1), kSeed);
  Archive archive(cvt, 5);
  const EvaluatedBatch batch = random_batch(500, 5, derive_key(kSeed, 6));
  archive.add(batch);
  // Every filled cell holds the best valid candidate that maps to it.
  for (int cell = 0; cell < archive.cells(); ++cell) {
    double best = -kInf;
    for (int i = 0; i < batch.size(); ++i) {
      if (batch.valid[i] && cvt->locate(batch.descriptors.col(i).data()) == cell) {
        best = std::max(best, batch.fitness[i]);
      }
    }
    EXPECT_EQ(archive.fitness()[cell], best) << "cell " << cell;
    EXPECT_EQ(archive.is_filled(cell), best > -kInf);
  }
}

}  // namespace
}  // namespace qdfleet
