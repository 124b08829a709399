// QD-PG's archive of state descriptors and its novelty reward (Pierrot et al. 2022; QDax's
// containers/archive.py and score_euclidean_novelty). A first-in-first-out store of at most
// max_size descriptors. A batch enters in order: a descriptor is kept when it is farther
// than acceptance_threshold from every descriptor held before the batch and from every
// descriptor of the batch kept before it; once full, a kept one replaces the oldest.
//
// The novelty of a state descriptor is scaling_ratio times the mean squared distance to its
// `neighbours` nearest held descriptors. With fewer held, the mean is over all of them (QDax
// pads with infinitely far points, which makes the reward infinite: a Walker2d's two feet
// have only four contact states, fewer than QDax's five neighbours); an empty archive gives 0.
//
// Queries against the held descriptors use a k-d tree (nanoflann), rebuilt after each
// insertion, so a batch's novelty against 10,000 positions costs microseconds a state;
// insert_brute_force() and novelty_brute_force() are the references they are tested against.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

namespace qdfleet {

struct StateArchiveSettings {
  double acceptance_threshold = 0.1;
  int64_t max_size = 10000;
  int neighbours = 5;
  double scaling_ratio = 1.0;
};

class StateArchive {
 public:
  // Throws std::invalid_argument on a dimension, size or neighbour count below 1.
  StateArchive(int dim, StateArchiveSettings settings);
  ~StateArchive();
  // Copies rebuild their own tree.
  StateArchive(const StateArchive& other);
  StateArchive& operator=(const StateArchive& other);

  int dim() const { return dim_; }
  int64_t size() const { return size_; }
  // Descriptors ever kept (the next slot is kept() % max_size).
  int64_t kept() const { return kept_; }
  const Eigen::MatrixXf& data() const { return data_; }  // dim x size

  // Offers the columns of `states` (dim rows) in order.
  void insert(const Eigen::MatrixXf& states);
  // The novelty of each column of `states`. Safe to call from several threads at once.
  Eigen::VectorXf novelty(const Eigen::MatrixXf& states) const;
  // The same by scanning every held descriptor.
  void insert_brute_force(const Eigen::MatrixXf& states);
  Eigen::VectorXf novelty_brute_force(const Eigen::MatrixXf& states) const;

  // The contents as bytes and back; load() throws std::runtime_error on bytes that are not an
  // archive of this dimension and size.
  std::string save() const;
  void load(const std::string& bytes);

 private:
  struct Index;
  // Squared distance from x to the nearest of the first `count` columns of `points`.
  float nearest_squared(const Eigen::MatrixXf& points, int64_t count, const float* x) const;
  // Squared distance from x to the nearest held descriptor, through the tree when there is one.
  float nearest_held_squared(const float* x) const;
  void insert_with(const Eigen::MatrixXf& states, bool tree);
  void rebuild_index();

  int dim_;
  StateArchiveSettings settings_;
  int64_t size_ = 0, kept_ = 0;
  Eigen::MatrixXf data_;  // dim x size_, grown as descriptors are kept
  std::unique_ptr<Index> index_;  // over data_; null when empty or of many dimensions
};

}  // namespace qdfleet
