// ES, NS-ES, NSR-ES and NSRA-ES (Salimans et al. 2017; Conti et al. 2018) with a passive
// archive, as the MEMES reference runs them. A meta-population of M ES members (M = 1 for
// plain ES); each generation:
//   ask:  the means that moved since they were last evaluated, then the N samples of one
//         member drawn with probability proportional to the novelty of its last evaluated
//         mean (uniform until every member has one);
//   tell: the evaluated means are offered to the archive and join the novelty archive, then
//         the drawn member takes an ES step on fitness (ES), novelty (NS-ES), or the ranks
//         of w * fitness + (1 - w) * novelty (NSR-ES, NSRA-ES; weight_ranks: the weighted
//         ranks instead).
// NSRA-ES (the reference's schedule): the first generation's means set the best fitness
// (their minimum, as the reference's initial population); then a generation whose new mean
// does not beat the best counts as stagnating; after more than stagnation_generations of
// them w falls by weight_step every generation until a new mean reaches the best again;
// otherwise w rises by weight_step every generation (capped at 1).
#pragma once

#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "master/emitters/es_member.h"
#include "proto/emitters/es_family.pb.h"

namespace qdfleet {

class EsFamilyEmitter final : public Emitter {
 public:
  using Config = config::EsFamily;
  static constexpr bool kAsynchronous = false;  // an ES step needs all its samples
  static constexpr int kDefaultPopulation = 512;  // samples per step (MEMES Table 2)
  // Throws ConfigError naming the field.
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  EsFamilyEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  int counted_evaluations(const CandidateBatch& candidates) const override;
  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const std::vector<EsMember>& members() const { return members_; }
  double fitness_weight() const { return weight_; }
  int stagnation() const { return stagnation_; }
  bool decreasing() const { return decreasing_; }
  // The member ask() chose for its last generation.
  int chosen() const { return chosen_; }

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  int choose(uint64_t generation, const Archive& archive);
  // NSRA-ES: one generation's step of w, given the fitness of its new mean.
  void adapt_weight(double fitness);

  config::EsFamily config_;
  TaskSpec spec_;
  uint64_t seed_;
  std::vector<EsMember> members_;
  NoveltyScorer novelty_;
  double weight_;
  int stagnation_ = 0;
  bool decreasing_ = false;
  bool has_best_ = false;
  double best_fitness_ = 0;
  // Layout of the last ask(): the members whose means lead the batch, and the stepping one.
  std::vector<int> mean_members_;
  int chosen_ = 0;
};

}  // namespace qdfleet
