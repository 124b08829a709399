// An evaluator that runs nothing: for benchmarks of the master and the network, and for
// tests. It has the task's shapes (genotype, descriptor, episode length) and answers at once
// with a pseudo-result that is a pure function of the genotype's bits and the episode seed:
// fitness + qd_offset uniform in [0, 1), each descriptor uniform in the task's bounds, every
// candidate valid, every episode the task's full length. Selected by qd-worker
// --null-evaluator; it records no trajectories, so emitters that learn from transitions
// cannot run on it.
#pragma once

#include <cstdint>

#include "common/tasks/task_spec.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

class NullEvaluator final : public Evaluator {
 public:
  explicit NullEvaluator(TaskSpec spec);
  int genotype_dim() const override { return spec_.genotype_dim; }
  int descriptor_dim() const override { return spec_.descriptor_dim; }
  bool runs_episodes() const override { return spec_.episode_length > 0; }
  void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                double* descriptors, uint8_t* valid, int32_t* steps) override;
  // The same from each candidate's identity (common/wire/work_unit.h recipe_identity)
  // instead of its genotype, so that a worker answers without rebuilding the candidates
  // (qd-worker --null-recipes).
  void evaluate_identities(const uint64_t* identities, int count, double* fitness, double* descriptors,
                           uint8_t* valid, int32_t* steps) const;

 private:
  TaskSpec spec_;
};

}  // namespace qdfleet
