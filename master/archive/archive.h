// The archive (repertoire) of elites: one column per cell in contiguous Eigen arrays.
// Single-threaded by design: only the master's event loop touches it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "master/archive/cell_locator.h"

namespace qdfleet {

class Rng;

// One generation's evaluated candidates, column i = candidate i.
struct EvaluatedBatch {
  Eigen::MatrixXf genotypes;    // genotype_dim x n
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

  // Restores one elite (checkpoint load). Throws std::invalid_argument on a bad cell or
  // mismatched sizes.
  void restore_cell(int cell, double fitness, const double* descriptor, const float* genotype);

 private:
  std::shared_ptr<const CellLocator> locator_;
  Eigen::VectorXd fitness_;
  Eigen::MatrixXd descriptors_;
  Eigen::MatrixXf genotypes_;
  std::vector<uint8_t> filled_flag_;
  std::vector<int> filled_list_;  // insertion order; for O(1) uniform selection
  // Scratch for add(), kept to avoid allocating per batch.
  std::vector<int> best_in_cell_;
  std::vector<int> touched_;
};

}  // namespace qdfleet
