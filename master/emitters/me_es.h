// ME-ES (Colas, Madhavan, Huizinga & Clune 2020), explore-exploit variant: one ES emitter
// whose mean is offered to the archive every generation. It optimises fitness for
// switch_every generations, then novelty for as many, and so on; at each switch it restarts
// with a fresh optimiser from the fittest elite (to exploit) or the most novel elite (to
// explore), the novelty being measured against the novelty archive of the offered means.
//
// Generation t's batch: [mean, N samples].
#pragma once

#include <string>

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "master/emitters/es_member.h"
#include "proto/emitters/me_es.pb.h"

namespace qdfleet {

class MeEsEmitter final : public Emitter {
 public:
  using Config = config::MeEs;
  static constexpr bool kAsynchronous = false;  // an ES step needs all its samples
  static constexpr int kDefaultPopulation = 1000;  // QDax's; the MEMES paper uses 10,000
  // Throws ConfigError naming the field.
  static void validate(const Config& config, const std::string& where);

  MeEsEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const EsMember& member() const { return member_; }
  // Whether generation t optimises novelty.
  bool explores(uint64_t generation) const;

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  config::MeEs config_;
  TaskSpec spec_;
  EsMember member_;
  NoveltyScorer novelty_;
};

}  // namespace qdfleet
