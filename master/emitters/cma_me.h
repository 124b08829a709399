// CMA-ME (Fontaine, Togelius, Nikolaidis & Hoover, GECCO 2020) and CMA-MAE (Fontaine &
// Nikolaidis, GECCO 2023): a pool of CMA-ES emitters (master/emitters/cma_es.h) whose
// samples are offered to the archive. Each emitter ranks its own population by what the
// candidates did to the archive (config::CmaMe::Ranking), updates its distribution with that
// ranking, and restarts from a uniformly drawn elite with the initial step size when CMA-ES's
// stopping conditions hold, when the ranking's values are flat, and (restart rule
// NO_IMPROVEMENT, CMA-ME's) when none of its candidates entered the archive. The parents of
// an update are the best half of the ranking (pyribs' "mu" selection, the CMA-MAE paper's
// CMA-ME baseline).
//
// Outcomes are judged against the archive as it was before the generation's insertion (the
// batch insertion of Lim et al.; every emitter of a generation sees the same archive). With
// an archive learning rate alpha below 1 each cell has a threshold t, min_threshold at
// first; a candidate "enters" when its fitness f beats t, and its improvement is f - t. The
// k candidates of one generation that beat a cell's threshold move it, as pyribs does in a
// batch, to (1 - alpha)^k t + (1 - (1 - alpha)^k) mean(f). The archive itself stays
// elitist: it is CMA-MAE's result archive, the one the metrics read; emitters restart from
// its elites (the paper's restarts draw from the thresholded archive, whose elites are the
// last to beat a threshold rather than the best).
//
// Generation 0 starts every emitter at the centre of the task's initial-genotype box (the
// papers' x0 = 0 for the benchmark functions). The pool's emitters propose in turns: the
// emitters_per_generation with the fewest evaluations since their last restart (QDax's
// pool), every emitter by default (pyribs).
// Candidates are dense genotypes, clipped to the task's bounds (CMA-ES is told the
// unclipped samples' ranking).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "master/emitters/cma_es.h"
#include "master/emitters/emitter.h"
#include "proto/emitters/cma_me.pb.h"

namespace qdfleet {

// Candidate indices best first: valid before invalid, then higher stage first, then higher
// value, ties by index. All of CMA-ME's rankings are this order with their own stages and
// values (the improvement ranking's stage is new cell 2, improved 1, neither 0).
std::vector<int> rank_by_stage_then_value(const std::vector<int>& candidates, const std::vector<uint8_t>& valid,
                                          const std::vector<int>& stage, const std::vector<double>& value);

// The threshold of a cell after k candidates with mean fitness `mean_fitness` beat
// `threshold` in one generation, at learning rate `alpha` (CMA-MAE).
double annealed_threshold(double threshold, int k, double mean_fitness, double alpha);

class CmaMeEmitter final : public Emitter {
 public:
  using Config = config::CmaMe;
  static constexpr bool kAsynchronous = false;  // an emitter's update needs its whole population
  // Throws ConfigError naming `where`.pool_size, ... on values out of range.
  static void validate(const Config& config, const std::string& where);
  // The pool's distributions; the covariances, n x n doubles twice over per emitter, dominate,
  // and the advice names the separable variant when they do not fit.
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  CmaMeEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);

  std::string save_state() const override;
  void load_state(const std::string& state) override;

  int pool_size() const { return static_cast<int>(members_.size()); }
  const CmaEs& member(int m) const { return members_[m]; }
  // Candidates emitter m proposed since its last restart.
  uint64_t member_evaluations(int m) const { return evaluations_[m]; }
  uint64_t restarts() const { return restarts_; }  // all emitters', since the run began
  // CMA-MAE's cell thresholds (empty until the first tell, and always for CMA-ME).
  const std::vector<double>& thresholds() const { return thresholds_; }

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates, const Evaluations& evaluations,
                      Archive& archive) override;

  // The emitters that propose this generation, in ascending order.
  std::vector<int> proposers() const;
  bool annealing() const { return config_.archive_learning_rate() < 1; }
  bool restarts_without_improvement() const;
  // Emitter m starts again from a uniformly drawn elite (the box's centre while the archive
  // is empty), with the initial step size and, for the random-direction ranking, a new
  // direction.
  void restart(int m, uint64_t generation, const Archive& archive);
  // A random direction in descriptor space: N(0, I) scaled by the descriptor box (pyribs').
  Eigen::VectorXd draw_direction(uint64_t key) const;

  config::CmaMe config_;
  Eigen::VectorXf lower_, upper_;
  Eigen::VectorXd centre_;
  Eigen::VectorXd descriptor_range_;  // upper - lower, per descriptor
  uint64_t seed_;
  double min_threshold_;

  std::vector<CmaEs> members_;
  std::vector<uint64_t> evaluations_;
  Eigen::MatrixXd directions_;  // descriptor_dim x pool (random-direction ranking)
  std::vector<double> thresholds_;
  uint64_t restarts_ = 0;
};

}  // namespace qdfleet
