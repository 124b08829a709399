// The Evaluator of the physics tasks: one RobotEpisode (one Bullet world) per instance,
// that is per worker thread, reused for every candidate.
#pragma once

#include "common/tasks/evaluator.h"
#include "worker/physics/episode.h"

namespace qdfleet {

class RobotEvaluator final : public Evaluator {
 public:
  // Throws ConfigError if config.name() is not a physics task or its parameters are bad.
  explicit RobotEvaluator(const config::TaskConfig& config);
  int genotype_dim() const override { return episode_.genotype_dim(); }
  int descriptor_dim() const override { return episode_.descriptor_dim(); }
  // Invalid candidates get fitness 0, descriptor 0 and valid 0.
  void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                double* descriptors, uint8_t* valid, int32_t* steps) override;
  bool runs_episodes() const override { return true; }
  // MLP controllers with per-step rewards (not the hexapod's open loop or circle reward).
  TrajectoryShape trajectory_shape() const override;
  void evaluate_recording(const float* genotypes, int count, const int64_t* seeds, const float* exploration,
                          double* fitness,
                          double* descriptors, uint8_t* valid, std::vector<float>& rows,
                          int32_t* steps, uint8_t* terminated) override;

  RobotEpisode& episode() { return episode_; }

 private:
  RobotEpisode episode_;
};

}  // namespace qdfleet
