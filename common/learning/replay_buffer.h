// The learners' replay buffer: a ring of at most `capacity` transitions (s, a, r, s', done,
// and the state descriptor of s when state_dim > 0),
// filled in the order transitions are added and overwriting the oldest once full (QDax's
// ReplayBuffer). Sampling is uniform with replacement and keyed: the batch of a key is a
// pure function of the key and the buffer's contents.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/learning/trajectory.h"

namespace qdfleet {

// A batch of transitions, one per column.
struct TransitionBatch {
  Eigen::MatrixXf obs, actions, next_obs;  // obs_dim / action_dim x n
  Eigen::VectorXf rewards, dones;          // n; done 1: no bootstrap after the step
  Eigen::MatrixXf states;                  // state_dim x n: the state descriptor of obs
  int size() const { return static_cast<int>(rewards.size()); }
};

class ReplayBuffer {
 public:
  // Throws std::invalid_argument on a capacity or size below 1 (state_dim below 0).
  ReplayBuffer(int64_t capacity, int obs_dim, int action_dim, int state_dim = 0);

  int64_t capacity() const { return capacity_; }
  int64_t size() const { return size_; }
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  int state_dim() const { return state_dim_; }
  // Transitions ever added (the ring position is added() % capacity()).
  int64_t added() const { return added_; }

  // Appends the trajectory's steps in order (none for an empty one). Throws std::invalid_argument on a shape that
  // is not the buffer's.
  void add(const Trajectory& trajectory);
  // n transitions drawn uniformly with replacement by stream `key`. Throws std::logic_error
  // when the buffer is empty.
  TransitionBatch sample(int n, uint64_t key) const;
  // The observation (obs_dim floats) of ring slot `slot` (< size()).
  const float* observation(int64_t slot) const { return rows_.data() + slot * stride_; }
  // Transition i of the ring (i < size()), for tests.
  TransitionBatch at(int64_t i) const;

  // The contents as bytes and back (checkpoints). load() throws std::runtime_error on bytes
  // that are not a buffer of this shape and capacity; a buffer saved before state
  // descriptors were kept loads with zero state descriptors.
  std::string save() const;
  void load(std::string_view bytes);
  // Transitions [first, added()) as bytes, and those bytes appended to a buffer of the same
  // shape that has had exactly `first` added: it then holds what this one holds (and save()
  // gives the same bytes). save_since throws std::out_of_range when the ring no longer holds
  // them all (first < added() - capacity()) or first > added(); append throws
  // std::runtime_error on bytes of another shape or another start, changing nothing.
  std::string save_since(int64_t first) const;
  void append(std::string_view transitions);
  // Bytes a full buffer of this shape holds.
  static uint64_t bytes_when_full(int64_t capacity, int obs_dim, int action_dim, int state_dim = 0);

 private:
  // An uninitialised batch of n transitions, and slot's transition into its column j.
  TransitionBatch batch(int n) const;
  void copy_to(int64_t slot, TransitionBatch& b, int j) const;
  // The ring slot of the next transition, grown into when the ring is not yet full.
  int64_t next_slot();
  void put(int64_t slot, const float* obs, const float* action, float reward, const float* next_obs,
           float done, const float* state);

  int64_t capacity_;
  int obs_dim_, action_dim_, state_dim_;
  int64_t size_ = 0, added_ = 0;
  // One row of `stride_` floats a transition: obs, action, reward, next_obs, done, state
  // descriptor. Grown as
  // transitions arrive, so a large capacity costs nothing until it is used.
  int stride_;
  std::vector<float> rows_;
};

}  // namespace qdfleet
