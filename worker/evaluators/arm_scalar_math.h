// The planar arm's kinematics one link at a time, for the CUDA kernel (cuda_kernels.cu) and
// its host-side check (tests/unit/cuda_kernel_math_test.cc). The CPU evaluator
// (arm_evaluator.cc) computes the same quantities with Eigen's vectorised sin and cos and
// sums them in another order: its descriptors and these agree within kArmDescriptorTolerance,
// its fitness and this within kArmFitnessTolerance (relative), so a CUDA run's archive is
// close to, but not bit-identical with, a CPU run's.
#pragma once

#include <cmath>

#include "common/host_device.h"

namespace qdfleet::arm_math {

constexpr double kArmDescriptorTolerance = 1e-5;  // absolute, in the [0, 1] descriptor box
constexpr double kArmFitnessTolerance = 1e-9;     // relative to the std

// Fitness -std(clip(x)) and descriptor the end effector's position in [0, 1]^2, as
// arm_kinematics (arm_evaluator.h): float angles and sums, the std in double on genes
// shifted by the first.
QDFLEET_HOST_DEVICE inline double kinematics(const float* x, int n, double* descriptor) {
  constexpr float kPi = 3.14159265358979323846f;
  const float first = fminf(fmaxf(x[0], 0.0f), 1.0f);
  float angle = 0, cos_sum = 0, sin_sum = 0;
  double sum = 0, square_sum = 0;
  for (int i = 0; i < n; ++i) {
    const float g = fminf(fmaxf(x[i], 0.0f), 1.0f);
    angle += 2.0f * kPi * g - kPi;
    cos_sum += cosf(angle);
    sin_sum += sinf(angle);
    const double shifted = static_cast<double>(g - first);
    sum += shifted;
    square_sum += shifted * shifted;
  }
  const float inv = 1.0f / (2.0f * static_cast<float>(n));
  descriptor[0] = static_cast<double>(cos_sum * inv + 0.5f);
  descriptor[1] = static_cast<double>(sin_sum * inv + 0.5f);
  const double mean = sum / n;
  const double variance = fmax(0.0, square_sum / n - mean * mean);
  return -sqrt(variance);
}

}  // namespace qdfleet::arm_math
