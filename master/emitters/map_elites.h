// MAP-Elites (Mouret & Clune 2015): generation 0 (or any generation that finds the archive
// empty) draws initial genotypes as the task initialises them (TaskSpec::init_lower/upper);
// afterwards the children come from parents drawn uniformly from the filled cells, varied
// by Iso+LineDD (two parents a child; the default), Gaussian or polynomial mutation (one
// parent a child) or SBX crossover with polynomial mutation (two children a pair).
#pragma once

#include <string>

#include "common/rng.h"

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "proto/emitters/map_elites.pb.h"

namespace qdfleet {

class MapElitesEmitter final : public Emitter {
 public:
  using Config = config::MapElites;
  static constexpr bool kAsynchronous = true;  // each child stands alone
  // Throws ConfigError naming `where`.batch_size, ... on values out of range.
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  // Throws ConfigError when polynomial mutation or SBX have no finite range (see
  // config::GeneRange).
  MapElitesEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);

  // The candidates ask() proposes, for emitters built on MAP-Elites (ME-Sampling). Isoline
  // children name their parents, archive elites copied into the batch, and the positions
  // of their noise (CandidateBatch::add_isoline_child): the workers rebuild them, and only
  // those that enter the archive are ever built on the master.
  CandidateBatch children(uint64_t generation, const Archive& archive);

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  // The children of parents drawn with `rng` from a non-empty archive, by the operators
  // other than Iso+LineDD.
  Eigen::MatrixXf vary(const Archive& archive, Rng& rng) const;
  // The Iso+LineDD children of parents drawn with `rng` from a non-empty archive, as recipes.
  CandidateBatch isoline_children(const Archive& archive, Rng& rng) const;

  config::MapElites config_;
  int batch_size_;
  int initial_population_;
  double range_min_ = 0, range_max_ = 0;     // polynomial mutation and SBX
  Eigen::VectorXf lower_, upper_;            // clipping bounds
  TaskSpec spec_;                            // for the initial genotypes
  uint64_t seed_;
};

}  // namespace qdfleet
