#include "master/learning/replay_buffer.h"

#include <cstring>
#include <stdexcept>

#include "common/rng.h"

namespace qdfleet {

ReplayBuffer::ReplayBuffer(int64_t capacity, int obs_dim, int action_dim)
    : capacity_(capacity), obs_dim_(obs_dim), action_dim_(action_dim),
      stride_(2 * obs_dim + action_dim + 2) {
  if (capacity < 1 || obs_dim < 1 || action_dim < 1)
    throw std::invalid_argument("replay buffer: capacity and sizes must be at least 1");
}

uint64_t ReplayBuffer::bytes_when_full(int64_t capacity, int obs_dim, int action_dim) {
  return static_cast<uint64_t>(capacity) * static_cast<uint64_t>(2 * obs_dim + action_dim + 2) * 4;
}

void ReplayBuffer::put(int64_t slot, const float* obs, const float* action, float reward,
                       const float* next_obs, float done) {
  float* row = rows_.data() + slot * stride_;
  std::memcpy(row, obs, sizeof(float) * obs_dim_);
  row += obs_dim_;
  std::memcpy(row, action, sizeof(float) * action_dim_);
  row += action_dim_;
  *row++ = reward;
  std::memcpy(row, next_obs, sizeof(float) * obs_dim_);
  row += obs_dim_;
  *row = done;
}

void ReplayBuffer::add(const Trajectory& t) {
  const int steps = t.steps();
  if (steps == 0 && t.obs.cols() == 0) return;  // an invalid evaluation's: nothing happened
  if (t.obs.rows() != obs_dim_ || t.actions.rows() != action_dim_ || t.obs.cols() != steps + 1 ||
      t.actions.cols() != steps)
    throw std::invalid_argument("replay buffer: trajectory of the wrong shape");
  for (int s = 0; s < steps; ++s) {
    const int64_t slot = added_ % capacity_;
    if (slot >= size_) {
      rows_.resize(static_cast<size_t>(slot + 1) * stride_);
      size_ = slot + 1;
    }
    const float done = (t.terminated && s == steps - 1) ? 1.0f : 0.0f;
    put(slot, t.obs.col(s).data(), t.actions.col(s).data(), t.rewards[s], t.obs.col(s + 1).data(), done);
    ++added_;
  }
}

TransitionBatch ReplayBuffer::batch(int n) const {
  TransitionBatch b;
  b.obs.resize(obs_dim_, n);
  b.actions.resize(action_dim_, n);
  b.next_obs.resize(obs_dim_, n);
  b.rewards.resize(n);
  b.dones.resize(n);
  return b;
}

void ReplayBuffer::copy_to(int64_t slot, TransitionBatch& b, int j) const {
  const float* row = rows_.data() + slot * stride_;
  std::memcpy(b.obs.col(j).data(), row, sizeof(float) * obs_dim_);
  row += obs_dim_;
  std::memcpy(b.actions.col(j).data(), row, sizeof(float) * action_dim_);
  row += action_dim_;
  b.rewards[j] = *row++;
  std::memcpy(b.next_obs.col(j).data(), row, sizeof(float) * obs_dim_);
  row += obs_dim_;
  b.dones[j] = *row;
}

TransitionBatch ReplayBuffer::sample(int n, uint64_t key) const {
  if (size_ == 0) throw std::logic_error("replay buffer: sampling an empty buffer");
  TransitionBatch b = batch(n);
  Rng rng(key);
  for (int j = 0; j < n; ++j) copy_to(static_cast<int64_t>(rng.index(static_cast<uint64_t>(size_))), b, j);
  return b;
}

TransitionBatch ReplayBuffer::at(int64_t i) const {
  if (i < 0 || i >= size_) throw std::out_of_range("replay buffer: no transition " + std::to_string(i));
  TransitionBatch b = batch(1);
  copy_to(i, b, 0);
  return b;
}

namespace {
constexpr char kMagic[8] = {'q', 'd', 'r', 'b', 'u', 'f', '1', '\0'};
}

std::string ReplayBuffer::save() const {
  std::string out(kMagic, sizeof(kMagic));
  const int64_t header[5] = {capacity_, obs_dim_, action_dim_, size_, added_};
  out.append(reinterpret_cast<const char*>(header), sizeof(header));
  out.append(reinterpret_cast<const char*>(rows_.data()), rows_.size() * sizeof(float));
  return out;
}

void ReplayBuffer::load(const std::string& bytes) {
  int64_t header[5];
  if (bytes.size() < sizeof(kMagic) + sizeof(header) || bytes.compare(0, sizeof(kMagic), kMagic, sizeof(kMagic)) != 0)
    throw std::runtime_error("replay buffer: not a saved buffer");
  std::memcpy(header, bytes.data() + sizeof(kMagic), sizeof(header));
  if (header[0] != capacity_ || header[1] != obs_dim_ || header[2] != action_dim_)
    throw std::runtime_error("replay buffer: saved with another capacity or shape");
  const int64_t size = header[3], added = header[4];
  if (size < 0 || size > capacity_ || added < size || (added < capacity_ && added != size))
    throw std::runtime_error("replay buffer: inconsistent counters");
  const size_t floats = static_cast<size_t>(size) * stride_;
  if (bytes.size() != sizeof(kMagic) + sizeof(header) + floats * sizeof(float))
    throw std::runtime_error("replay buffer: wrong length");
  rows_.resize(floats);
  std::memcpy(rows_.data(), bytes.data() + sizeof(kMagic) + sizeof(header), floats * sizeof(float));
  size_ = size;
  added_ = added;
}

}  // namespace qdfleet
