// The archive (repertoire) of elites: one column per cell in contiguous Eigen arrays.
// Single-threaded by design: only the master's event loop touches it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "master/archive/cell_locator.h"

namespace qdfleet {

class Rng;

// How an elite was made, when it is an Iso+LineDD child of two elites (common/variation/es_noise.h
// isoline_child): a worker that holds the parents rebuilds it from these few numbers, so a
// new elite can be announced to the fleet without its genotype. parent1 0: none known.
struct EliteRecipe {
  int64_t parent1 = 0, parent2 = 0;  // elite ids
  float iso_sigma = 0, line_sigma = 0;
  uint64_t key = 0, iso_element = 0, line_element = 0;
};

// One generation's evaluated candidates, column i = candidate i.
struct EvaluatedBatch {
  Eigen::MatrixXf genotypes;    // genotype_dim x n, or none when genotype_of is set
  // Writes candidate i's genotype (genotype_dim floats): the archive asks only for the
  // candidates that enter it, so the genotypes of the others are never built.
  std::function<void(int i, float* out)> genotype_of;
  // Candidate i's recipe, when it has one (else parent1 0); optional.
  std::function<EliteRecipe(int i)> recipe_of;
  Eigen::VectorXd fitness;      // n
  Eigen::MatrixXd descriptors;  // descriptor_dim x n
  std::vector<uint8_t> valid;   // n; 0 = invalid (dead, failed, ...)
  int size() const { return static_cast<int>(fitness.size()); }
};

struct InsertStats {
  int offered = 0;
  int rejected_invalid = 0;  // invalid flag or non-finite fitness/descriptor
  int added_new_cell = 0;    // entered an empty cell
  int improved = 0;          // replaced a worse elite
  int inserted() const { return added_new_cell + improved; }
  InsertStats& operator+=(const InsertStats& o) {
    offered += o.offered;
    rejected_invalid += o.rejected_invalid;
    added_new_cell += o.added_new_cell;
    improved += o.improved;
    return *this;
  }
};

class Archive {
 public:
  // Throws std::invalid_argument when locator is null or genotype_dim < 1.
  Archive(std::shared_ptr<const CellLocator> locator, int genotype_dim);

  // Batch insertion as in Lim et al. 2022 (Appendix A.1, "Archive Addition"), independent
  // of the order inside the batch:
  //  (i) drop invalid and non-finite candidates; (ii) per cell keep the best candidate
  //  (ties: the lowest batch index); (iii) it enters if the cell is empty or its fitness is
  //  strictly greater than the elite's; (iv) write genotype, fitness, descriptor.
  // When `entered` is given, (*entered)[i] is set to 1 for the candidates that became elites.
  // Throws std::invalid_argument when the batch's shapes do not match the archive.
  InsertStats add(const EvaluatedBatch& batch, std::vector<uint8_t>* entered = nullptr);

  // `n` filled cell indices drawn uniformly with replacement. Precondition: filled() > 0.
  std::vector<int> sample_cells(int n, Rng& rng) const;

  int cells() const { return locator_->cells(); }
  int descriptor_dim() const { return locator_->descriptor_dim(); }
  int genotype_dim() const { return static_cast<int>(genotypes_.rows()); }
  int filled() const { return static_cast<int>(filled_list_.size()); }
  bool is_filled(int cell) const { return filled_flag_[cell] != 0; }
  // Filled cell indices in ascending order.
  std::vector<int> filled_cells() const;
  // Filled cells in the order selection indexes them (the order they were first filled).
  // Checkpoints store elites in this order so that a resumed run selects the same parents.
  const std::vector<int>& selection_order() const { return filled_list_; }

  const CellLocator& locator() const { return *locator_; }
  std::shared_ptr<const CellLocator> locator_ptr() const { return locator_; }
  const Eigen::VectorXd& fitness() const { return fitness_; }  // -inf where empty
  const Eigen::MatrixXd& descriptors() const { return descriptors_; }
  const Eigen::MatrixXf& genotypes() const { return genotypes_; }
  // The identity of a cell's elite: a number no other elite of this archive had (0 where
  // empty), and a digest of its genotype (common/genotype_digest.h). Workers cache elites
  // under it, so a child can name its parents instead of carrying them.
  int64_t elite_id(int cell) const { return elite_id_[cell]; }
  uint64_t elite_digest(int cell) const { return elite_digest_[cell]; }
  // The ids of the elites replaced since the last call (improved cells' former elites; at
  // most the last 4 x cells()).
  std::vector<int64_t> take_retired() { return std::move(retired_); }
  // The elites that entered since the last call, as (elite id, cell); one replaced since
  // has another id in its cell now (at most the last 4 x cells()).
  std::vector<std::pair<int64_t, int>> take_entered() { return std::move(entered_); }
  // The recipe of a cell's elite (parent1 0 when it has none, e.g. restored or initial).
  const EliteRecipe& elite_recipe(int cell) const { return elite_recipe_[cell]; }

  // Restores one elite (checkpoint load); it gets a new elite id. Throws std::invalid_argument on a bad cell or
  // mismatched sizes.
  void restore_cell(int cell, double fitness, const double* descriptor, const float* genotype);

 private:
  std::shared_ptr<const CellLocator> locator_;
  Eigen::VectorXd fitness_;
  Eigen::MatrixXd descriptors_;
  Eigen::MatrixXf genotypes_;
  std::vector<int64_t> elite_id_;
  std::vector<uint64_t> elite_digest_;
  std::vector<EliteRecipe> elite_recipe_;
  std::vector<int64_t> retired_;
  std::vector<std::pair<int64_t, int>> entered_;
  int64_t next_elite_id_ = 1;
  std::vector<uint8_t> filled_flag_;
  std::vector<int> filled_list_;  // insertion order; for O(1) uniform selection
  // Scratch for add(), kept to avoid allocating per batch.
  std::vector<int> best_in_cell_;
  std::vector<int> touched_;
};

}  // namespace qdfleet
