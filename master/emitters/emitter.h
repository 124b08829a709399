// The emitter half of an algorithm: ask() proposes candidates, tell() takes their
// evaluations. It knows nothing of LCM or workers: the master is its scoring function.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "master/archive/archive.h"
#include "master/archive/candidate_batch.h"

namespace qdfleet {

// The evaluations of a CandidateBatch, column i = candidate i.
struct Evaluations {
  Eigen::VectorXd fitness;      // n
  Eigen::MatrixXd descriptors;  // descriptor_dim x n
  std::vector<uint8_t> valid;   // n; 0 = invalid (dead, failed, quarantined, ...)
  int size() const { return static_cast<int>(fitness.size()); }
  Evaluations slice(int first, int count) const;
};

// Candidates `indices` of a batch with their evaluations, ready for Archive::add.
EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations,
                      const std::vector<int>& indices);
// All of them.
EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations);

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Master-side time of an emitter, accumulated (benchmarks split a generation with it).
struct EmitterTimes {
  double ask_s = 0;      // proposing candidates
  double novelty_s = 0;  // novelty scores and novelty-archive upkeep
  double tell_s = 0;     // the rest of tell(): ES updates, archive insertion
};

class Emitter {
 public:
  virtual ~Emitter() = default;
  // Candidates of `generation`. Deterministic: a pure function of the emitter state, the
  // archive and the generation number (the RNG is keyed by it).
  virtual CandidateBatch ask(uint64_t generation, const Archive& archive) = 0;
  // The evaluations of ask(generation), possibly truncated to the budget; in asynchronous
  // mode (only for an algorithm whose registry row says so, registry.h) one work unit's
  // share at a time.
  virtual InsertStats tell(uint64_t generation, const CandidateBatch& candidates,
                           const Evaluations& evaluations, Archive& archive) = 0;
  // Opaque state for checkpoints; empty when the emitter is stateless.
  virtual std::string save_state() const { return {}; }
  // Throws ConfigError on a state it cannot read.
  virtual void load_state(const std::string& /*state*/) {}

  const EmitterTimes& times() const { return times_; }

 protected:
  EmitterTimes times_;
};

}  // namespace qdfleet
