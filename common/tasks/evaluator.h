// The scoring seam: (genotypes, episode seeds) -> (fitness, descriptors, validity). The
// workers score through it, and so do the tests that score without a worker; the
// implementations are in worker/evaluators/. One Evaluator per thread, so implementations
// may keep mutable state (e.g. a physics world) without locks.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "common/tasks/trajectory_shape.h"

namespace qdfleet {

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  virtual int genotype_dim() const = 0;
  virtual int descriptor_dim() const = 0;
  // Evaluates `count` genotypes stored contiguously (genotype_dim floats each). Writes
  // fitness[count], descriptors[count * descriptor_dim] and valid[count] (0 = the
  // candidate must not enter the archive), and, unless `steps` is null, steps[count]: the
  // control steps each candidate's episode ran (0 when invalid, or for a task without
  // episodes). The result for a candidate is a pure function of its genotype and seed: the
  // same on every worker, thread and run.
  virtual void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                        double* descriptors, uint8_t* valid, int32_t* steps) = 0;
  // Whether candidates run episodes whose steps evaluate() counts (the robot tasks).
  virtual bool runs_episodes() const { return false; }

  // Observation, action and state-descriptor sizes when the task is an MDP whose episodes
  // the evaluator can record for the learners (eval_batch_t.trajectory_chunk_rows); empty
  // otherwise.
  virtual TrajectoryShape trajectory_shape() const { return {}; }
  // evaluate() that also records each candidate's trajectory: appends its rows (layout of
  // qdwire::trajectory_chunk_t, nothing for an invalid candidate) to `rows` and writes
  // steps[count] (0 when invalid) and terminated[count]. Only for a trajectory_shape().
  // exploration (count values, or null for none): a candidate's exploration noise scale;
  // 0 evaluates its policy as it is, > 0 records an exploring episode (the deep-RL agents'
  // training data) whose fitness and descriptor are those of the episode it ran.
  virtual void evaluate_recording(const float* /*genotypes*/, int /*count*/, const int64_t* /*seeds*/,
                                  const float* /*exploration*/, double* /*fitness*/, double* /*descriptors*/,
                                  uint8_t* /*valid*/, std::vector<float>& /*rows*/, int32_t* /*steps*/,
                                  uint8_t* /*terminated*/) {
    throw std::logic_error("this task records no trajectories");
  }
};

}  // namespace qdfleet
