// MEMES (Flageat, Lim & Cully, "Enhancing MAP-Elites with Multiple Parallel Evolution
// Strategies"): E independent ES emitters, the first floor(explore_proportion * E)
// optimising novelty against a FIFO novelty archive and the rest fitness. Every generation
// each emitter evaluates its mean (offered to the archive) and its samples (for its
// gradient). A stale counter per emitter resets when its mean enters the archive and grows
// otherwise; above max_stale the emitter restarts from a uniformly drawn elite with a fresh
// optimiser, and its next generation evaluates only the samples around that elite (it is
// in the archive already). Only the means enter the novelty archive.
//
// MEMES-all (offer_samples), as the MEMES reference: the samples are offered first, then
// the means; a stale counter resets when its mean enters the archive of gradient offspring
// alone (the best mean per cell so far), whatever the samples did.
//
// Generation t's batch: one group per emitter, in order: [mean (unless just restarted),
// N samples].
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "master/emitters/es_member.h"
#include "proto/emitters/memes.pb.h"

namespace qdfleet {

class MemesEmitter final : public Emitter {
 public:
  using Config = config::Memes;
  static constexpr bool kAsynchronous = false;  // an ES step needs all its samples
  static constexpr int kDefaultPopulation = 512;  // samples per emitter (MEMES Table 2)
  // Throws ConfigError naming the field.
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  MemesEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  int counted_evaluations(const CandidateBatch& candidates) const override;
  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const std::vector<EsMember>& members() const { return members_; }
  const NoveltyScorer& novelty() const { return novelty_; }
  // Restarts so far (all emitters).
  uint64_t restarts() const { return restarts_; }

  // Where emitter e's candidates are in the batch ask() makes now.
  struct Group {
    int first = 0;
    bool with_mean = true;
  };
  std::vector<Group> layout() const;

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;
  // MEMES-all: which of `means` (offered together) enter the archive of gradient offspring.
  std::vector<uint8_t> enter_mean_archive(const EvaluatedBatch& means, const Archive& archive);

  config::Memes config_;
  TaskSpec spec_;
  uint64_t seed_;
  std::vector<EsMember> members_;
  NoveltyScorer novelty_;
  std::unordered_map<int, double> mean_best_;  // MEMES-all: cell -> best mean's fitness
  uint64_t restarts_ = 0;
};

}  // namespace qdfleet
