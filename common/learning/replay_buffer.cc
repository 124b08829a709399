#include "common/learning/replay_buffer.h"

#include <cstring>
#include <stdexcept>

#include "common/learning/policy_improvement.h"

namespace qdfleet {

ReplayBuffer::ReplayBuffer(int64_t capacity, int obs_dim, int action_dim, int state_dim)
    : capacity_(capacity), obs_dim_(obs_dim), action_dim_(action_dim), state_dim_(state_dim),
      stride_(2 * obs_dim + action_dim + 2 + state_dim) {
  if (capacity < 1 || obs_dim < 1 || action_dim < 1 || state_dim < 0)
    throw std::invalid_argument("replay buffer: capacity and sizes must be at least 1");
}

uint64_t ReplayBuffer::bytes_when_full(int64_t capacity, int obs_dim, int action_dim, int state_dim) {
  return static_cast<uint64_t>(capacity) * static_cast<uint64_t>(2 * obs_dim + action_dim + 2 + state_dim) * 4;
}

void ReplayBuffer::put(int64_t slot, const float* obs, const float* action, float reward,
                       const float* next_obs, float done, const float* state) {
  float* row = rows_.data() + slot * stride_;
  std::memcpy(row, obs, sizeof(float) * obs_dim_);
  row += obs_dim_;
  std::memcpy(row, action, sizeof(float) * action_dim_);
  row += action_dim_;
  *row++ = reward;
  std::memcpy(row, next_obs, sizeof(float) * obs_dim_);
  row += obs_dim_;
  *row++ = done;
  if (state_dim_ > 0) std::memcpy(row, state, sizeof(float) * state_dim_);
}

void ReplayBuffer::add(const Trajectory& t) {
  const int steps = t.steps();
  if (steps == 0 && t.obs.cols() == 0) return;  // an invalid evaluation's: nothing happened
  if (t.obs.rows() != obs_dim_ || t.actions.rows() != action_dim_ || t.obs.cols() != steps + 1 ||
      t.actions.cols() != steps || (state_dim_ > 0 && (t.states.rows() != state_dim_ || t.states.cols() != steps + 1)))
    throw std::invalid_argument("replay buffer: trajectory of the wrong shape");
  for (int s = 0; s < steps; ++s) {
    const int64_t slot = next_slot();
    const float done = (t.terminated && s == steps - 1) ? 1.0f : 0.0f;
    put(slot, t.obs.col(s).data(), t.actions.col(s).data(), t.rewards[s], t.obs.col(s + 1).data(), done,
        state_dim_ > 0 ? t.states.col(s).data() : nullptr);
    ++added_;
  }
}

int64_t ReplayBuffer::next_slot() {
  const int64_t slot = added_ % capacity_;
  if (slot >= size_) {
    rows_.resize(static_cast<size_t>(slot + 1) * stride_);
    size_ = slot + 1;
  }
  return slot;
}

TransitionBatch ReplayBuffer::batch(int n) const {
  TransitionBatch b;
  b.obs.resize(obs_dim_, n);
  b.actions.resize(action_dim_, n);
  b.next_obs.resize(obs_dim_, n);
  b.rewards.resize(n);
  b.dones.resize(n);
  b.states.resize(state_dim_, n);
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
  b.dones[j] = *row++;
  if (state_dim_ > 0) std::memcpy(b.states.col(j).data(), row, sizeof(float) * state_dim_);
}

TransitionBatch ReplayBuffer::sample(int n, uint64_t key) const {
  if (size_ == 0) throw std::logic_error("replay buffer: sampling an empty buffer");
  TransitionBatch b = batch(n);
  const std::vector<int64_t> slots = replay_slots(n, key, size_);
  for (int j = 0; j < n; ++j) copy_to(slots[static_cast<size_t>(j)], b, j);
  return b;
}

TransitionBatch ReplayBuffer::at(int64_t i) const {
  if (i < 0 || i >= size_) throw std::out_of_range("replay buffer: no transition " + std::to_string(i));
  TransitionBatch b = batch(1);
  copy_to(i, b, 0);
  return b;
}

namespace {
// Version 1 (no state descriptors): 5 counters; version 2: 6.
constexpr char kMagicV1[8] = {'q', 'd', 'r', 'b', 'u', 'f', '1', '\0'};
constexpr char kMagic[8] = {'q', 'd', 'r', 'b', 'u', 'f', '2', '\0'};
}  // namespace

std::string ReplayBuffer::save() const {
  std::string out(kMagic, sizeof(kMagic));
  const int64_t header[6] = {capacity_, obs_dim_, action_dim_, state_dim_, size_, added_};
  out.append(reinterpret_cast<const char*>(header), sizeof(header));
  out.append(reinterpret_cast<const char*>(rows_.data()), rows_.size() * sizeof(float));
  return out;
}

namespace {
constexpr char kDeltaMagic[8] = {'q', 'd', 'r', 'b', 'd', 'l', 't', '1'};
// obs, action and state dimensions, first, count.
constexpr size_t kDeltaHeader = sizeof(kDeltaMagic) + 5 * sizeof(int64_t);
}  // namespace

std::string ReplayBuffer::save_since(int64_t first) const {
  if (first > added_ || first < added_ - capacity_ || first < 0)
    throw std::out_of_range("replay buffer: transitions from " + std::to_string(first) + " are not held (" +
                            std::to_string(added_) + " added, capacity " + std::to_string(capacity_) + ")");
  const int64_t count = added_ - first;
  std::string out(kDeltaMagic, sizeof(kDeltaMagic));
  const int64_t header[5] = {obs_dim_, action_dim_, state_dim_, first, count};
  out.append(reinterpret_cast<const char*>(header), sizeof(header));
  out.reserve(kDeltaHeader + static_cast<size_t>(count) * stride_ * sizeof(float));
  for (int64_t i = first; i < added_; ++i)
    out.append(reinterpret_cast<const char*>(rows_.data() + (i % capacity_) * stride_), stride_ * sizeof(float));
  return out;
}

void ReplayBuffer::append(std::string_view bytes) {
  if (bytes.size() < kDeltaHeader || bytes.compare(0, sizeof(kDeltaMagic), kDeltaMagic, sizeof(kDeltaMagic)) != 0)
    throw std::runtime_error("replay buffer: not saved transitions");
  int64_t header[5];
  std::memcpy(header, bytes.data() + sizeof(kDeltaMagic), sizeof(header));
  if (header[0] != obs_dim_ || header[1] != action_dim_ || header[2] != state_dim_)
    throw std::runtime_error("replay buffer: transitions of another shape");
  if (header[3] != added_)
    throw std::runtime_error("replay buffer: transitions from " + std::to_string(header[3]) + " for a buffer of " +
                             std::to_string(added_));
  const int64_t count = header[4];
  if (count < 0 || bytes.size() - kDeltaHeader != static_cast<uint64_t>(count) * stride_ * sizeof(float))
    throw std::runtime_error("replay buffer: transitions of the wrong length");
  const char* data = bytes.data() + kDeltaHeader;
  for (int64_t i = 0; i < count; ++i) {
    const int64_t slot = next_slot();
    std::memcpy(rows_.data() + slot * stride_, data + i * stride_ * sizeof(float), stride_ * sizeof(float));
    ++added_;
  }
}

void ReplayBuffer::load(std::string_view bytes) {
  const bool v1 = bytes.size() >= sizeof(kMagic) && bytes.compare(0, sizeof(kMagicV1), kMagicV1, sizeof(kMagicV1)) == 0;
  if (!v1 && (bytes.size() < sizeof(kMagic) || bytes.compare(0, sizeof(kMagic), kMagic, sizeof(kMagic)) != 0))
    throw std::runtime_error("replay buffer: not a saved buffer");
  int64_t header[6] = {};  // capacity, obs, action, state, size, added
  const size_t header_bytes = (v1 ? 5 : 6) * sizeof(int64_t);
  if (bytes.size() < sizeof(kMagic) + header_bytes) throw std::runtime_error("replay buffer: not a saved buffer");
  if (v1) {
    std::memcpy(header, bytes.data() + sizeof(kMagic), 3 * sizeof(int64_t));
    std::memcpy(header + 4, bytes.data() + sizeof(kMagic) + 3 * sizeof(int64_t), 2 * sizeof(int64_t));
  } else {
    std::memcpy(header, bytes.data() + sizeof(kMagic), header_bytes);
  }
  if (header[0] != capacity_ || header[1] != obs_dim_ || header[2] != action_dim_ ||
      (!v1 && header[3] != state_dim_))
    throw std::runtime_error("replay buffer: saved with another capacity or shape");
  const int64_t size = header[4], added = header[5];
  if (size < 0 || size > capacity_ || added < size || (added < capacity_ && added != size))
    throw std::runtime_error("replay buffer: inconsistent counters");
  const int saved_stride = v1 ? stride_ - state_dim_ : stride_;
  const size_t floats = static_cast<size_t>(size) * saved_stride;
  const char* data = bytes.data() + sizeof(kMagic) + header_bytes;
  if (bytes.size() != sizeof(kMagic) + header_bytes + floats * sizeof(float))
    throw std::runtime_error("replay buffer: wrong length");
  rows_.assign(static_cast<size_t>(size) * stride_, 0.0f);
  for (int64_t r = 0; r < size; ++r)  // a version-1 row gets zero state descriptors
    std::memcpy(rows_.data() + r * stride_, data + r * saved_stride * sizeof(float), saved_stride * sizeof(float));
  size_ = size;
  added_ = added;
}

}  // namespace qdfleet
