// ME-ES (Colas, Madhavan, Huizinga & Clune 2020), explore-exploit variant, as MEMES
// (App. A.2, Table 2), PBT-ME (Alg. 4, Table 4) and QDax's mees_emitter run it: one ES
// emitter whose updated mean is offered to the archive every generation. Every
// switch_every generations it takes a mode (alternating, exploring first; or by a fair
// coin) and restarts with a fresh optimiser from an elite:
//   explore: uniformly among the explore_elites most novel elites (novelty against the
//            novelty archive of the offered means);
//   exploit: with probability 0.5 uniformly among the exploit_elites fittest elites,
//            otherwise among the exploit_elites fittest of the last `recent` means that
//            entered the archive.
// A restarted mean is an elite already: its first generation evaluates only the samples.
//
// Generation t's batch: [mean (unless just restarted), N samples].
#pragma once

#include <deque>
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
  static constexpr int kDefaultPopulation = 10000;  // MEMES Table 2
  static constexpr float kDefaultL2 = 0.01f;        // MEMES Table 2
  // Throws ConfigError naming the field.
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  MeEsEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  int counted_evaluations(const CandidateBatch& candidates) const override;
  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const EsMember& member() const { return member_; }
  const NoveltyScorer& novelty() const { return novelty_; }
  // The mode of the period that starts at generation `period_start` (a multiple of
  // switch_every): a pure function of the seed and the period.
  bool explores_from(uint64_t period_start) const;

  struct Recent {
    Eigen::VectorXf genotype;
    double fitness;
  };
  const std::deque<Recent>& recent() const { return recent_; }

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;
  // The elite the next period starts from. Precondition: archive.filled() > 0.
  Eigen::VectorXf restart_point(uint64_t generation, bool explore, const Archive& archive);

  config::MeEs config_;
  TaskSpec spec_;
  uint64_t seed_;
  EsMember member_;
  NoveltyScorer novelty_;
  std::deque<Recent> recent_;  // the last means that entered the archive, oldest first
};

}  // namespace qdfleet
