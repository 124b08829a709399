#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "worker/evaluators/arm_evaluator.h"

namespace qdfleet {
namespace {

std::vector<double> descriptor_of(std::vector<float> x) {
  std::vector<double> d(2);
  arm_kinematics(x.data(), static_cast<int>(x.size()), d.data());
  return d;
}

TEST(ArmKinematics, ReferenceDescriptorsFromSpec) {
  const struct {
    std::vector<float> x;
    double d0, d1;
  } cases[] = {
      {{0.5f, 0.5f, 0.5f, 0.5f}, 1.0, 0.5},
      {std::vector<float>(6, 0.0f), 0.5, 0.5},
      {{0.25f, 0.5f}, 0.5, 0.0},
      {{0.75f, 0.5f}, 0.5, 1.0},
      {{0.0f, 0.5f}, 0.0, 0.5},
  };
  for (const auto& c : cases) {
    const auto d = descriptor_of(c.x);
    EXPECT_NEAR(d[0], c.d0, 1e-6) << "genotype size " << c.x.size();
    EXPECT_NEAR(d[1], c.d1, 1e-6) << "genotype size " << c.x.size();
  }
}

TEST(ArmKinematics, ConstantGenotypeHasZeroFitness) {
  std::vector<float> x(100, 0.3f);
  double d[2];
  EXPECT_EQ(arm_kinematics(x.data(), 100, d), 0.0);
}

TEST(ArmKinematics, FitnessIsMinusPopulationStdOfClippedGenotype) {
  std::vector<float> x = {0.0f, 1.0f, 2.0f, -1.0f};  // clipped to 0, 1, 1, 0
  double d[2];
  EXPECT_NEAR(arm_kinematics(x.data(), 4, d), -0.5, 1e-7);
}

TEST(ArmEvaluator, NoiseFreeIsSeedIndependentAndValid) {
  config::ArmTask task;
  task.set_dof(10);
  ArmEvaluator eval(task);
  std::vector<float> g(20, 0.4f);
  g[3] = g[13] = 0.9f;  // two copies of one genotype
  int64_t seeds[2] = {1, 999};
  double f[2], d[4];
  uint8_t v[2];
  eval.evaluate(g.data(), 2, seeds, f, d, v, nullptr);
  EXPECT_EQ(f[0], f[1]);
  EXPECT_EQ(d[0], d[2]);
  EXPECT_TRUE(v[0] && v[1]);
}

TEST(ArmEvaluator, NoisyVariantDependsOnlyOnSeed) {
  config::ArmTask task;
  task.set_dof(8);
  task.set_genotype_noise(0.05);
  task.set_fitness_noise(0.05);
  task.set_descriptor_noise(0.05);
  ArmEvaluator a(task), b(task);
  std::vector<float> g(16, 0.5f);
  int64_t seeds[2] = {7, 8};
  double fa[2], da[4], fb[2], db[4];
  uint8_t va[2], vb[2];
  a.evaluate(g.data(), 2, seeds, fa, da, va, nullptr);
  b.evaluate(g.data(), 2, seeds, fb, db, vb, nullptr);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(fa[i], fb[i]);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(da[i], db[i]);
  EXPECT_NE(fa[0], fa[1]);  // same genotype, different seeds
  EXPECT_NE(da[0], da[2]);
}

TEST(ArmEvaluator, NoisyFitnessSpreadMatchesConfiguredStd) {
  config::ArmTask task;
  task.set_dof(4);
  task.set_fitness_noise(0.1);
  ArmEvaluator eval(task);
  const int n = 20000;
  std::vector<float> g(4 * n, 0.5f);
  std::vector<int64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = 1000 + i;
  std::vector<double> f(n), d(2 * n);
  std::vector<uint8_t> v(n);
  eval.evaluate(g.data(), n, seeds.data(), f.data(), d.data(), v.data(), nullptr);
  double mean = 0, sq = 0;
  for (double x : f) mean += x;
  mean /= n;
  for (double x : f) sq += (x - mean) * (x - mean);
  EXPECT_NEAR(mean, 0.0, 0.005);
  EXPECT_NEAR(std::sqrt(sq / n), 0.1, 0.005);
}

}  // namespace
}  // namespace qdfleet
