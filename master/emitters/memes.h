// MEMES (Flageat, Lim & Cully, "Enhancing MAP-Elites with Multiple Parallel Evolution
// Strategies"): E independent ES emitters, a proportion of them optimising novelty against a
// FIFO novelty archive and the rest fitness. Every generation each emitter evaluates its
// mean (offered to the archive) and its samples (for its gradient). A stale counter per
// emitter resets when its offer enters the archive and grows otherwise; above max_stale the
// emitter restarts from a uniformly drawn elite with a fresh optimiser. MEMES-all
// (offer_samples) offers the samples too.
//
// Generation t's batch: emitter e's group [mean, N samples] at [e (N + 1), (e + 1)(N + 1)).
// The descriptors of the offers go into the novelty archive before the samples are scored.
#pragma once

#include <string>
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

  MemesEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const std::vector<EsMember>& members() const { return members_; }
  const NoveltyScorer& novelty() const { return novelty_; }
  // Restarts so far (all emitters).
  uint64_t restarts() const { return restarts_; }

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  int group_size() const { return 1 + members_.front().es.population(); }

  config::Memes config_;
  TaskSpec spec_;
  uint64_t seed_;
  std::vector<EsMember> members_;
  NoveltyScorer novelty_;
  uint64_t restarts_ = 0;
};

}  // namespace qdfleet
