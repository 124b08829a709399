// ME-Sampling: MAP-Elites for noisy tasks, where each child is evaluated `samples` times
// (with different episode seeds) and the mean fitness and descriptor of its valid
// evaluations enter the archive (a child with none is invalid). The repeats of a child share
// its genotype as one base on the wire.
//
// Generation t's batch: child c's evaluations at [c S, (c + 1) S).
#pragma once

#include <string>

#include "master/emitters/emitter.h"
#include "master/emitters/map_elites.h"
#include "proto/emitters/me_sampling.pb.h"

namespace qdfleet {

class MeSamplingEmitter final : public Emitter {
 public:
  using Config = config::MeSampling;
  static constexpr bool kAsynchronous = false;  // a child's repeats are averaged together
  // Throws ConfigError naming the field.
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  MeSamplingEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);

  // Mean of each child's valid evaluations (exposed for tests).
  static EvaluatedBatch average(const CandidateBatch& candidates, const Evaluations& evaluations,
                                int samples);

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  MapElitesEmitter map_elites_;
  int samples_;
};

}  // namespace qdfleet
