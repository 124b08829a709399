// Random search (proto/emitters/random_search.proto): uniform genotypes in the task's
// initialisation box, inserted as they come. Stateless: generation g's draws are keyed by
// (seed, g), so it resumes without saving anything.
#pragma once

#include <cstdint>
#include <string>

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "proto/emitters/random_search.pb.h"

namespace qdfleet {

class RandomSearchEmitter final : public Emitter {
 public:
  using Config = config::RandomSearch;
  static constexpr bool kAsynchronous = true;  // each candidate stands alone
  // Throws ConfigError naming `where`.batch_size when it is out of range.
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);
  RandomSearchEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  int batch_size_;
  TaskSpec spec_;
  uint64_t seed_;
};

}  // namespace qdfleet
