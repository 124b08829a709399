// The scoring seam on the worker side: (genotypes, episode seeds) -> (fitness, descriptors,
// validity). One Evaluator per worker thread, so implementations may keep mutable state
// (e.g. a physics world) without locks.
#pragma once

#include <cstdint>

namespace qdfleet {

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  virtual int genotype_dim() const = 0;
  virtual int descriptor_dim() const = 0;
  // Evaluates `count` genotypes stored contiguously (genotype_dim floats each). Writes
  // fitness[count], descriptors[count * descriptor_dim] and valid[count] (0 = the
  // candidate must not enter the archive). The result for a candidate is a pure function
  // of its genotype and seed: the same on every worker, thread and run.
  virtual void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                        double* descriptors, uint8_t* valid) = 0;
};

}  // namespace qdfleet
