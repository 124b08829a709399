// The CUDA back-end's per-candidate arithmetic, run on the host: the kernels run the same
// functions (function_math.h, arm_scalar_math.h), so what is checked here is what a device
// computes, up to its sin, sinf and cos. And what the back-end refuses, in every build.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "common/config_error.h"
#include "common/tasks/function_tasks.h"
#include "worker/evaluators/arm_evaluator.h"
#include "worker/evaluators/arm_scalar_math.h"
#include "worker/evaluators/cuda_evaluator.h"

namespace qdfleet {
namespace {

TEST(ArmScalarMath, AgreesWithTheCpuEvaluatorWithinTheDocumentedTolerances) {
  std::mt19937 rng(7);
  // Genes outside [0, 1] too: both clip them.
  std::uniform_real_distribution<float> gene(-0.2f, 1.2f);
  double worst_descriptor = 0;
  for (int n : {1, 2, 7, 100, 1000}) {
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<float> x(n);
      for (float& v : x) v = trial % 10 == 0 ? 0.37f : gene(rng);  // constant genotypes too
      double cpu[2], scalar[2];
      const double f_cpu = arm_kinematics(x.data(), n, cpu);
      const double f_scalar = arm_math::kinematics(x.data(), n, scalar);
      ASSERT_NEAR(f_scalar, f_cpu, arm_math::kArmFitnessTolerance * std::max(1e-12, std::abs(f_cpu))) << "n " << n;
      if (f_cpu == 0) {
        EXPECT_EQ(f_scalar, 0.0) << "a constant genotype's std is exactly 0";
      }
      for (int k = 0; k < 2; ++k) {
        ASSERT_NEAR(scalar[k], cpu[k], arm_math::kArmDescriptorTolerance) << "n " << n << " descriptor " << k;
        worst_descriptor = std::max(worst_descriptor, std::abs(scalar[k] - cpu[k]));
      }
    }
  }
  // The tolerance is not vacuous: the two sum in different orders.
  EXPECT_GT(worst_descriptor, 0.0);
}

TEST(FunctionMath, EachFunctionsKernelIsItsCpuEvaluatorBitForBit) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> gene(-7.0f, 7.0f);
  for (const FunctionTaskInfo& f : function_tasks()) {
    for (int n : {2, 3, 10, 101}) {
      std::vector<float> x(n);
      for (float& v : x) v = gene(rng);
      double cpu[2], kernel[2];
      const double f_cpu = f.evaluate(x.data(), n, cpu);
      const double f_kernel = function_math::evaluate(f.id, x.data(), n, kernel);
      EXPECT_EQ(f_kernel, f_cpu) << f.name << " n " << n;
      EXPECT_EQ(kernel[0], cpu[0]) << f.name;
      EXPECT_EQ(kernel[1], cpu[1]) << f.name;
    }
  }
}

config::TaskConfig task_named(const std::string& name) {
  config::TaskConfig task;
  task.set_name(name);
  return task;
}

TEST(CudaBackEnd, SaysWhichTasksHaveNoKernel) {
  EXPECT_EQ(cuda_kernel_missing(task_named("arm")), "");
  EXPECT_EQ(cuda_kernel_missing(task_named("rastrigin_qdax")), "");
  config::TaskConfig noisy = task_named("arm");
  noisy.mutable_arm()->set_fitness_noise(0.01);
  EXPECT_NE(cuda_kernel_missing(noisy).find("noisy arm"), std::string::npos);
  EXPECT_NE(cuda_kernel_missing(task_named("ant_uni")).find("has no CUDA kernel"), std::string::npos);
  EXPECT_NE(cuda_kernel_missing(task_named("nope")).find("unknown task"), std::string::npos);
  config::TaskConfig external = task_named("mine");
  external.mutable_external()->set_genotype_dim(3);
  EXPECT_NE(cuda_kernel_missing(external).find("external"), std::string::npos);
}

TEST(CudaBackEnd, TheDeviceOptionIsCpuOrAUsableCudaDevice) {
  EXPECT_FALSE(cuda_device_option("cpu"));
  EXPECT_THROW(cuda_device_option("gpu"), ConfigError);
  if (cuda_unavailable().empty()) {
    EXPECT_TRUE(cuda_device_option("cuda"));
  } else {
    EXPECT_THROW(cuda_device_option("cuda"), ConfigError);
    EXPECT_THROW(make_cuda_evaluator(task_named("arm")), ConfigError);
  }
  if (!cuda_built()) {
    EXPECT_NE(cuda_unavailable().find("no CUDA back-end"), std::string::npos);
  }
}

}  // namespace
}  // namespace qdfleet
