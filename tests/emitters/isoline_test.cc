// ctest: qdfleet_emitters
#include "master/emitters/isoline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "common/variation/es_noise.h"
#include "common/rng.h"

namespace qdfleet {
namespace {

constexpr uint64_t kSeed = 99;
constexpr float kInf = std::numeric_limits<float>::infinity();

Eigen::VectorXf unbounded(int dim, float sign) {
  return Eigen::VectorXf::Constant(dim, sign * kInf);
}

// Mean and population standard deviation of each row.
void row_moments(const Eigen::MatrixXf& x, Eigen::VectorXd* mean, Eigen::VectorXd* sd) {
  const Eigen::MatrixXd xd = x.cast<double>();
  *mean = xd.rowwise().mean();
  *sd = ((xd.colwise() - *mean).array().square().rowwise().mean()).sqrt().matrix();
}

TEST(IsolineTest, EqualParentsGiveIsotropicNoise) {
  constexpr int kDim = 8, kChildren = 20000;
  constexpr float kIso = 0.01f;
  Eigen::VectorXf x1(kDim);
  x1 << 0.5f, 0.3f, 0.7f, 0.45f, 0.55f, 0.6f, 0.4f, 0.5f;
  const Eigen::MatrixXf parents = x1.replicate(1, kChildren);
  Rng rng(derive_key(kSeed, 1));
  const Eigen::MatrixXf children =
      isoline_variation(parents, parents, kIso, 0.1f, Eigen::VectorXf::Zero(kDim),
                        Eigen::VectorXf::Ones(kDim), rng);
  ASSERT_EQ(children.rows(), kDim);
  ASSERT_EQ(children.cols(), kChildren);
  Eigen::VectorXd mean, sd;
  row_moments(children, &mean, &sd);
  for (int g = 0; g < kDim; ++g) {
    // Standard errors: mean 7e-5, sd 5e-5.
    EXPECT_NEAR(mean[g], x1[g], 4e-4) << "gene " << g;
    EXPECT_NEAR(sd[g], kIso, 3e-4) << "gene " << g;
  }
  // Genes are independent: the correlation of two genes is near zero.
  const Eigen::MatrixXd centred = children.cast<double>().colwise() - mean;
  const double correlation = centred.row(0).dot(centred.row(1)) / kChildren / (sd[0] * sd[1]);
  EXPECT_NEAR(correlation, 0.0, 0.04);  // standard error 0.007
}

TEST(IsolineTest, WithoutIsoNoiseChildrenLieOnTheParentLine) {
  constexpr int kDim = 5, kChildren = 20000;
  constexpr float kLine = 0.2f;
  Rng parent_rng(derive_key(kSeed, 2));
  Eigen::MatrixXf x1(kDim, kChildren), x2(kDim, kChildren);
  for (int j = 0; j < kChildren; ++j) {
    for (int g = 0; g < kDim; ++g) {
      x1(g, j) = static_cast<float>(parent_rng.uniform());
      x2(g, j) = static_cast<float>(parent_rng.uniform());
    }
  }
  Rng rng(derive_key(kSeed, 3));
  const Eigen::MatrixXf children =
      isoline_variation(x1, x2, 0.0f, kLine, unbounded(kDim, -1), unbounded(kDim, 1), rng);

  double sum = 0, sum_sq = 0;
  for (int j = 0; j < kChildren; ++j) {
    const Eigen::VectorXd direction = (x2.col(j) - x1.col(j)).cast<double>();
    const Eigen::VectorXd offset = (children.col(j) - x1.col(j)).cast<double>();
    const double coefficient = offset.dot(direction) / direction.squaredNorm();
    // Nothing off the line beyond float rounding.
    ASSERT_LT((offset - coefficient * direction).norm(), 1e-5) << "child " << j;
    sum += coefficient;
    sum_sq += coefficient * coefficient;
  }
  const double mean = sum / kChildren;
  const double sd = std::sqrt(sum_sq / kChildren - mean * mean);
  EXPECT_NEAR(mean, 0.0, 7e-3);  // standard error 1.4e-3
  EXPECT_NEAR(sd, kLine, 5e-3);  // standard error 1e-3
}

TEST(IsolineTest, MatchesTheFormulaWithDocumentedNoiseOrder) {
  constexpr int kDim = 3, kChildren = 7;
  Rng parent_rng(derive_key(kSeed, 4));
  Eigen::MatrixXf x1(kDim, kChildren), x2(kDim, kChildren);
  for (int j = 0; j < kChildren; ++j) {
    for (int g = 0; g < kDim; ++g) {
      x1(g, j) = static_cast<float>(parent_rng.uniform());
      x2(g, j) = static_cast<float>(parent_rng.uniform());
    }
  }
  const uint64_t key = derive_key(kSeed, 5);
  Rng rng(key, 10);
  const Eigen::MatrixXf children =
      isoline_variation(x1, x2, 0.05f, 0.5f, unbounded(kDim, -1), unbounded(kDim, 1), rng);
  // n * dim + n normals in one draw: iso noise column by column, then one per child.
  std::vector<float> noise(kDim * kChildren + kChildren);
  fill_normal(key, 10, noise.data(), noise.size());
  EXPECT_EQ(rng.counter(), 10u + (noise.size() + 1) / 2);
  for (int j = 0; j < kChildren; ++j) {
    const float line = noise[kDim * kChildren + j];
    for (int g = 0; g < kDim; ++g) {
      const float expected =
          x1(g, j) + 0.05f * noise[j * kDim + g] + 0.5f * line * (x2(g, j) - x1(g, j));
      EXPECT_NEAR(children(g, j), expected, 1e-6f) << "gene " << g << " child " << j;
    }
  }
}

TEST(IsolineTest, ChildrenAreClippedToBounds) {
  constexpr int kDim = 4, kChildren = 2000;
  Eigen::VectorXf lower(kDim), upper(kDim);
  lower << 0, -1, 0.2f, 0;
  upper << 1, 0, 0.3f, 10;
  const Eigen::VectorXf middle = (lower + upper) / 2;
  const Eigen::MatrixXf x1 = middle.replicate(1, kChildren);
  const Eigen::MatrixXf x2 = upper.replicate(1, kChildren);
  Rng rng(derive_key(kSeed, 6));
  const Eigen::MatrixXf children = isoline_variation(x1, x2, 1.0f, 1.0f, lower, upper, rng);
  int at_lower = 0, at_upper = 0;
  for (int j = 0; j < kChildren; ++j) {
    for (int g = 0; g < kDim; ++g) {
      ASSERT_GE(children(g, j), lower[g]);
      ASSERT_LE(children(g, j), upper[g]);
      at_lower += children(g, j) == lower[g];
      at_upper += children(g, j) == upper[g];
    }
  }
  // Sigma 1 on narrow ranges: many children hit each bound.
  EXPECT_GT(at_lower, kChildren / 2);
  EXPECT_GT(at_upper, kChildren / 2);
}

TEST(IsolineTest, DeterministicGivenTheRng) {
  const Eigen::MatrixXf x1 = Eigen::MatrixXf::Constant(10, 50, 0.2f);
  const Eigen::MatrixXf x2 = Eigen::MatrixXf::Constant(10, 50, 0.8f);
  const Eigen::VectorXf lower = Eigen::VectorXf::Zero(10), upper = Eigen::VectorXf::Ones(10);
  Rng a(derive_key(kSeed, 7)), b(derive_key(kSeed, 7));
  const Eigen::MatrixXf first = isoline_variation(x1, x2, 0.05f, 0.1f, lower, upper, a);
  const Eigen::MatrixXf same = isoline_variation(x1, x2, 0.05f, 0.1f, lower, upper, b);
  EXPECT_TRUE((first.array() == same.array()).all());
  // The Rng moved on, so the next call differs.
  const Eigen::MatrixXf next = isoline_variation(x1, x2, 0.05f, 0.1f, lower, upper, a);
  EXPECT_FALSE((first.array() == next.array()).all());
}

TEST(IsolineTest, ShapeMismatchThrows) {
  Rng rng(kSeed);
  const Eigen::VectorXf lower = Eigen::VectorXf::Zero(3), upper = Eigen::VectorXf::Ones(3);
  EXPECT_THROW(isoline_variation(Eigen::MatrixXf::Zero(3, 4), Eigen::MatrixXf::Zero(3, 5), 0.1f,
                                 0.1f, lower, upper, rng),
               std::invalid_argument);
  EXPECT_THROW(isoline_variation(Eigen::MatrixXf::Zero(3, 4), Eigen::MatrixXf::Zero(2, 4), 0.1f,
                                 0.1f, lower, upper, rng),
               std::invalid_argument);
  EXPECT_THROW(isoline_variation(Eigen::MatrixXf::Zero(3, 4), Eigen::MatrixXf::Zero(3, 4), 0.1f,
                                 0.1f, Eigen::VectorXf::Zero(2), upper, rng),
               std::invalid_argument);
  EXPECT_EQ(rng.counter(), 0u);  // nothing drawn
}


// The matrix formula of the operator, with the generation's noise drawn in one go.
Eigen::MatrixXf isoline_by_matrix(const Eigen::MatrixXf& x1, const Eigen::MatrixXf& x2, float iso, float line,
                                  const Eigen::VectorXf& lower, const Eigen::VectorXf& upper, Rng& rng) {
  const Eigen::Index dim = x1.rows(), n = x1.cols();
  Eigen::VectorXf noise(dim * n + n);
  rng.normals(noise.data(), static_cast<size_t>(noise.size()));
  const Eigen::Map<const Eigen::MatrixXf> eps(noise.data(), dim, n);
  Eigen::MatrixXf children(dim, n);
  for (Eigen::Index j = 0; j < n; ++j)
    children.col(j) = (x1.col(j) + iso * eps.col(j) + (line * noise[dim * n + j]) * (x2.col(j) - x1.col(j)))
                          .cwiseMax(lower)
                          .cwiseMin(upper);
  return children;
}

TEST(IsolineTest, EachChildIsRebuiltAloneFromItsParentsAndNoisePositions) {
  // Odd and even genotype sizes and generation sizes: a child's noise may start on either
  // half of a Box-Muller pair, and the draw on an odd counter.
  for (const int dim : {1, 6, 7, 100}) {
    for (const int n : {1, 5, 8}) {
      Rng fill(derive_key(kSeed, 40, dim, n));
      const Eigen::MatrixXf x1 = Eigen::MatrixXf::NullaryExpr(dim, n, [&] { return static_cast<float>(fill.uniform()); });
      const Eigen::MatrixXf x2 = Eigen::MatrixXf::NullaryExpr(dim, n, [&] { return static_cast<float>(fill.uniform()); });
      const Eigen::VectorXf lower = Eigen::VectorXf::Constant(dim, 0.1f), upper = Eigen::VectorXf::Constant(dim, 0.9f);
      Rng a(derive_key(kSeed, 41), 3), b = a, c = a;
      const Eigen::MatrixXf children = isoline_variation(x1, x2, 0.05f, 0.3f, lower, upper, a);
      const Eigen::MatrixXf expected = isoline_by_matrix(x1, x2, 0.05f, 0.3f, lower, upper, b);
      EXPECT_EQ(a.counter(), b.counter()) << "the same draws are consumed";
      ASSERT_TRUE((children.array() == expected.array()).all()) << dim << "x" << n;
      const IsolineNoise noise = take_isoline_noise(c, dim, n);
      EXPECT_EQ(c.counter(), a.counter());
      for (int j = n - 1; j >= 0; --j) {
        Eigen::VectorXf child(dim);
        isoline_child(x1.col(j).data(), x2.col(j).data(), static_cast<size_t>(dim), noise.key, noise.iso_element(j),
                      0.05f, noise.line_element(j), 0.3f, lower.data(), upper.data(), child.data());
        EXPECT_TRUE((child.array() == children.col(j).array()).all()) << "child " << j << " of " << dim << "x" << n;
      }
    }
  }
}

TEST(IsolineTest, NormalElementsStartOnEitherHalfOfAPair) {
  std::vector<float> all(21);
  fill_normal(7, 5, all.data(), all.size());
  for (uint64_t first = 0; first < 10; ++first) {
    std::vector<float> part(11);
    normal_elements(7, 10 + first, part.data(), part.size());
    for (size_t j = 0; j < part.size(); ++j) EXPECT_EQ(part[j], all[first + j]) << first << " " << j;
  }
}

}  // namespace
}  // namespace qdfleet
