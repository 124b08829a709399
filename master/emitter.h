// The emitter half of an algorithm: ask() proposes candidates, tell() takes their
// evaluations. It knows nothing of LCM or workers: the master is its scoring function.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "archive.h"

namespace qdfleet {

class Emitter {
 public:
  virtual ~Emitter() = default;
  // Candidates of `generation`, genotype_dim x n. Deterministic: a pure function of the
  // emitter state, the archive and the generation number (the RNG is keyed by it).
  virtual Eigen::MatrixXf ask(uint64_t generation, const Archive& archive) = 0;
  // The evaluated candidates of ask(generation), possibly truncated to the budget; in
  // asynchronous mode one work unit's share of them at a time.
  virtual InsertStats tell(uint64_t generation, const EvaluatedBatch& batch, Archive& archive) = 0;
  // Opaque state for checkpoints; empty when the emitter is stateless.
  virtual std::string save_state() const { return {}; }
  // Throws ConfigError on a state it cannot read.
  virtual void load_state(const std::string& /*state*/) {}
};

}  // namespace qdfleet
