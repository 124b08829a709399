// Candidate batches: genotypes rebuilt from (base, scale, key), slices, the budget cut,
// and the cut into work units by count, bytes and bases.
#include <gtest/gtest.h>

#include "master/archive/candidate_batch.h"

namespace qdfleet {
namespace {

TEST(CandidateBatch, SliceAndTruncateKeepGenotypes) {
  Eigen::MatrixXf g = Eigen::MatrixXf::Random(4, 9);
  CandidateBatch b = CandidateBatch::from_genotypes(g);
  b.add_candidate(2, 0.5f, 1234);
  const CandidateBatch s = b.slice(2, 8);
  EXPECT_EQ(s.size(), 8);
  EXPECT_EQ(s.bases(), 7);  // bases 2..8; the perturbed candidate reuses base 2
  for (int i = 0; i < 8; ++i) EXPECT_TRUE((s.genotype(i).array() == b.genotype(2 + i).array()).all());
  b.truncate(3);
  EXPECT_EQ(b.size(), 3);
  EXPECT_TRUE((b.genotypes().array() == g.leftCols(3).array()).all());
}

// Two ES-like groups: a 1000-gene base, itself and 100 perturbations of it, twice.
CandidateBatch two_groups() {
  CandidateBatch b(1000);
  for (float value : {0.0f, 1.0f}) {
    const int base = b.add_base(Eigen::VectorXf::Constant(1000, value));
    b.add_candidate(base);
    for (int i = 0; i < 100; ++i) b.add_candidate(base, i % 2 ? -0.02f : 0.02f, 77 + i / 2);
  }
  return b;
}

TEST(CandidateBatch, UnitsRespectCountBytesAndShareBases) {
  const CandidateBatch b = two_groups();
  const UnitCost cost{300, 22, 4000, 32767};
  // Room for both bases: one unit.
  auto spans = split_into_units(b, 1000, 20000, cost);
  ASSERT_EQ(spans.size(), 1u);
  EXPECT_EQ(spans[0].count, 202);
  // Room for one base and its candidates only: cut at the second group.
  spans = split_into_units(b, 1000, 300 + 4000 + 101 * 22 + 10, cost);
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[0].count, 101);
  EXPECT_EQ(spans[1].first, 101);
  // The count limit applies too; spans tile the batch.
  spans = split_into_units(b, 50, 1 << 30, cost);
  int next = 0;
  for (const auto& s : spans) {
    EXPECT_EQ(s.first, next);
    EXPECT_LE(s.count, 50);
    next += s.count;
  }
  EXPECT_EQ(next, 202);
  // Never more distinct bases in a unit than the cost allows (the wire's int16 indices).
  CandidateBatch many = CandidateBatch::from_genotypes(Eigen::MatrixXf::Zero(1, 40000));
  spans = split_into_units(many, 1 << 30, 1 << 30, cost);
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[0].count, 32767);
}

TEST(CandidateBatch, ACandidateWhoseBaseAloneIsTooLargeGetsAUnitOfItsOwn) {
  const CandidateBatch b = two_groups();
  const auto spans = split_into_units(b, 1000, 1000, UnitCost{300, 22, 4000, 32767});
  ASSERT_EQ(spans.size(), 202u);
  for (const auto& s : spans) EXPECT_EQ(s.count, 1);
}

}  // namespace
}  // namespace qdfleet
