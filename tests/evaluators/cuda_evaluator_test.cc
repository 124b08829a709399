// The CUDA back-end against the CPU evaluators, on a device (label gpu: deploy/gpu-check.sh
// runs these; without a usable device each one skips and says why).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "worker/evaluators/arm_scalar_math.h"
#include "worker/evaluators/cuda_evaluator.h"
#include "worker/evaluators/evaluator_registry.h"

namespace qdfleet {
namespace {

struct Results {
  std::vector<double> fitness, descriptors;
  std::vector<uint8_t> valid;
  std::vector<int32_t> steps;
};

Results run(Evaluator& e, const std::vector<float>& genotypes, int count) {
  Results r;
  r.fitness.resize(count);
  r.descriptors.resize(2 * static_cast<size_t>(count));
  r.valid.resize(count);
  r.steps.assign(count, -1);
  const std::vector<int64_t> seeds(count, 1);
  e.evaluate(genotypes.data(), count, seeds.data(), r.fitness.data(), r.descriptors.data(), r.valid.data(),
             r.steps.data());
  return r;
}

config::TaskConfig task(const std::string& name, int n) {
  config::TaskConfig t;
  t.set_name(name);
  if (name == "arm")
    t.mutable_arm()->set_dof(n);
  else
    t.mutable_function()->set_dimensions(n);
  return t;
}

// Compares the device's results with the CPU's for `count` random genotypes of n genes.
// rel: allowed relative fitness difference; descriptor: allowed absolute difference.
void compare(const std::string& name, int n, int count, double rel, double descriptor) {
  const std::string unavailable = cuda_unavailable();
  if (!unavailable.empty()) GTEST_SKIP() << unavailable;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> gene(name == "arm" || name.find("qdax") != std::string::npos ? -0.1f : -6.0f,
                                             name == "arm" || name.find("qdax") != std::string::npos ? 1.1f : 6.0f);
  std::vector<float> genotypes(static_cast<size_t>(count) * n);
  for (float& g : genotypes) g = gene(rng);
  const config::TaskConfig t = task(name, n);
  std::unique_ptr<Evaluator> cpu = make_evaluator(t), gpu = make_cuda_evaluator(t);
  // Twice: the second reuses the device buffers.
  for (int round = 0; round < 2; ++round) {
    const Results a = run(*cpu, genotypes, count), b = run(*gpu, genotypes, count);
    for (int i = 0; i < count; ++i) {
      ASSERT_EQ(b.valid[i], a.valid[i]) << name << " candidate " << i;
      ASSERT_EQ(b.steps[i], 0);
      if (rel == 0)
        ASSERT_EQ(b.fitness[i], a.fitness[i]) << name << " candidate " << i;
      else
        ASSERT_NEAR(b.fitness[i], a.fitness[i], rel * std::max(1e-12, std::abs(a.fitness[i]))) << name << " " << i;
      for (int k = 0; k < 2; ++k) {
        if (descriptor == 0)
          ASSERT_EQ(b.descriptors[2 * i + k], a.descriptors[2 * i + k]) << name << " candidate " << i;
        else
          ASSERT_NEAR(b.descriptors[2 * i + k], a.descriptors[2 * i + k], descriptor) << name << " " << i;
      }
    }
  }
}

TEST(CudaEvaluator, TheArmWithinTheDocumentedTolerances) {
  compare("arm", 100, 1000, arm_math::kArmFitnessTolerance, arm_math::kArmDescriptorTolerance);
  compare("arm", 1000, 257, arm_math::kArmFitnessTolerance, arm_math::kArmDescriptorTolerance);
}

TEST(CudaEvaluator, TheSpheresBitForBit) {
  compare("sphere", 100, 1000, 0, 0);
  compare("sphere_qdax", 10, 300, 0, 0);
}

TEST(CudaEvaluator, TheRastriginsWithinTheDeviceCosLastBits) {
  compare("rastrigin", 100, 1000, 1e-12, 0);
  compare("rastrigin_qdax", 10, 300, 1e-12, 0);
  compare("rastrigin_proj_qdax", 100, 300, 1e-12, 0);
}

TEST(CudaEvaluator, AnEmptyUnitAndOneCandidate) {
  compare("arm", 10, 0, arm_math::kArmFitnessTolerance, arm_math::kArmDescriptorTolerance);
  compare("sphere", 10, 1, 0, 0);
}

}  // namespace
}  // namespace qdfleet
