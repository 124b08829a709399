#include "worker/evaluators/arm_evaluator.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "common/rng.h"

namespace qdfleet {

double arm_kinematics(const float* x, int n, double* descriptor) {
  thread_local Eigen::ArrayXf clipped, angles;
  clipped = Eigen::Map<const Eigen::ArrayXf>(x, n).max(0.0f).min(1.0f);
  constexpr float kPi = 3.14159265358979323846f;
  angles.resize(n);
  // Cumulative joint angles: each link's absolute orientation.
  float acc = 0;
  for (int i = 0; i < n; ++i) {
    acc += 2.0f * kPi * clipped[i] - kPi;
    angles[i] = acc;
  }
  const float inv = 1.0f / (2.0f * static_cast<float>(n));
  descriptor[0] = static_cast<double>(angles.cos().sum() * inv + 0.5f);
  descriptor[1] = static_cast<double>(angles.sin().sum() * inv + 0.5f);
  // Population std (as QDax), computed on values shifted by the first gene: exact 0 for a
  // constant genotype, and no cancellation when the genes are close to each other.
  thread_local Eigen::ArrayXd shifted;
  shifted = (clipped - clipped[0]).cast<double>();
  const double mean = shifted.mean();
  const double variance = std::max(0.0, shifted.square().mean() - mean * mean);
  return -std::sqrt(variance);
}

ArmEvaluator::ArmEvaluator(const config::ArmTask& task)
    : dof_(static_cast<int>(task.dof())),
      genotype_noise_(static_cast<float>(task.genotype_noise())),
      fitness_noise_(task.fitness_noise()),
      descriptor_noise_(task.descriptor_noise()),
      noisy_(task.dof()) {}

void ArmEvaluator::evaluate(const float* genotypes, int count, const int64_t* seeds,
                            double* fitness, double* descriptors, uint8_t* valid, int32_t* steps) {
  if (steps != nullptr) std::fill(steps, steps + count, 0);  // no episodes
  const bool noisy = genotype_noise_ > 0 || fitness_noise_ > 0 || descriptor_noise_ > 0;
  for (int i = 0; i < count; ++i) {
    const float* x = genotypes + static_cast<size_t>(i) * dof_;
    double* d = descriptors + 2 * i;
    if (!noisy) {
      fitness[i] = arm_kinematics(x, dof_, d);
    } else {
      Rng rng(derive_key(static_cast<uint64_t>(seeds[i]), 0));
      if (genotype_noise_ > 0) {
        rng.normals(noisy_.data(), noisy_.size());
        for (int k = 0; k < dof_; ++k) noisy_[k] = x[k] + genotype_noise_ * noisy_[k];
        x = noisy_.data();
      }
      fitness[i] = arm_kinematics(x, dof_, d);
      float z[3];
      rng.normals(z, 3);
      fitness[i] += fitness_noise_ * z[0];
      d[0] += descriptor_noise_ * z[1];
      d[1] += descriptor_noise_ * z[2];
    }
    valid[i] = std::isfinite(fitness[i]) && std::isfinite(d[0]) && std::isfinite(d[1]);
  }
}

}  // namespace qdfleet
