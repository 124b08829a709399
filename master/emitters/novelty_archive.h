// Novelty (Lehman & Stanley): the mean Euclidean distance from a descriptor to its k nearest
// neighbours in a novelty archive. The archive here is the FIFO of MEMES: fixed capacity,
// the oldest entry replaced by the newest. Queries use a k-d tree (nanoflann), rebuilt
// lazily after the archive changes, so scoring a generation's samples against 50,000 entries
// is cheap; novelty_brute_force() is the reference it is tested against.
#pragma once

#include <Eigen/Core>
#include <memory>

namespace qdfleet {

namespace checkpoint {
class NoveltyState;
}

class NoveltyArchive {
 public:
  // Throws std::invalid_argument when capacity < 1 or dim < 1. A growable archive doubles
  // its capacity instead of replacing the oldest entry (novelty against everything seen).
  NoveltyArchive(int capacity, int dim, bool growable = false);
  ~NoveltyArchive();
  NoveltyArchive(NoveltyArchive&&) noexcept;
  NoveltyArchive& operator=(NoveltyArchive&&) noexcept;

  // Appends descriptor d (dim values); when full, it replaces the oldest entry.
  void add(const double* d);
  int size() const { return size_; }
  int capacity() const { return static_cast<int>(points_.cols()); }
  int dim() const { return static_cast<int>(points_.rows()); }
  // Entries in storage order (dim x size); entry i is the i-th oldest once the ring wrapped
  // around `next_`.
  const Eigen::MatrixXd& points() const { return points_; }
  int next_slot() const { return next_; }
  bool growable() const { return growable_; }

  // Checkpoints. load() throws ConfigError on an inconsistent state.
  void save(checkpoint::NoveltyState* state) const;
  void load(const checkpoint::NoveltyState& state);

  // Novelty of each column of `queries` (dim x n): mean distance to its min(k, size())
  // nearest entries; 0 when the archive is empty. Not thread-safe (rebuilds the tree).
  Eigen::VectorXd novelty(const Eigen::MatrixXd& queries, int k);
  Eigen::VectorXd novelty_brute_force(const Eigen::MatrixXd& queries, int k) const;

 private:
  struct Index;
  Eigen::MatrixXd points_;  // dim x capacity
  int size_ = 0;
  int next_ = 0;
  bool growable_ = false;
  std::unique_ptr<Index> index_;  // null when stale
};

}  // namespace qdfleet
