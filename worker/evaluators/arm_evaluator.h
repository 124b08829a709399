// The planar arm (Lim et al. 2022; MEMES Sec. 4.1.1): genotype x in [0,1]^n (clipped),
// joint angles 2*pi*x - pi, fitness -std(x), descriptor = end-effector position mapped to
// [0,1]^2. The noisy variant
// perturbs the genotype, then the fitness and descriptor, with draws from the episode seed.
#pragma once

#include <vector>

#include "proto/config.pb.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

// Noise-free arm on one genotype of n genes; writes 2 descriptor values, returns fitness.
double arm_kinematics(const float* x, int n, double* descriptor);

class ArmEvaluator final : public Evaluator {
 public:
  explicit ArmEvaluator(const config::ArmTask& task);
  int genotype_dim() const override { return dof_; }
  int descriptor_dim() const override { return 2; }
  void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                double* descriptors, uint8_t* valid, int32_t* steps) override;

 private:
  int dof_;
  float genotype_noise_;
  double fitness_noise_, descriptor_noise_;
  std::vector<float> noisy_;  // scratch genotype for the noisy variant
};

}  // namespace qdfleet
