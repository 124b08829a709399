#include "worker/learner_replica.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace qdfleet {

std::string LearnerReplica::add(const qdwire::learner_chunk_t& c) {
  using Chunk = qdwire::learner_chunk_t;
  if (c.kind != Chunk::KIND_CRITIC && c.kind != Chunk::KIND_OBSERVATIONS) return "unknown kind";
  if (c.n_values < 1 || static_cast<size_t>(c.n_values) != c.values.size() || c.width < 1 || c.first < 0 ||
      c.total < 1 || c.n_values % c.width != 0)
    return "inconsistent sizes";
  for (float v : c.values)
    if (!std::isfinite(v)) return "non-finite values";
  const bool critic = c.kind == Chunk::KIND_CRITIC;
  if (critic) {
    if (c.learner < 0 || c.learner >= kMaxLearners || c.width != 1 || c.generation < 0 ||
        c.total > kMaxObservationFloats || c.first > c.total - c.n_values)
      return "critic chunk out of range";
  } else if (c.total > kMaxObservationFloats / c.width || c.first > INT64_MAX - c.n_values) {
    return "observations out of range";
  }
  if (c.run_id != run_id_) {
    *this = LearnerReplica();
    run_id_ = c.run_id;
  }
  if (critic) {
    Critic& k = critics_[c.learner];
    if (c.generation < k.generation) return {};  // an old one's late copy
    if (c.generation > k.generation || static_cast<int64_t>(k.values.size()) != c.total) {
      k.generation = c.generation;
      k.values.assign(static_cast<size_t>(c.total), 0.0f);
      k.have.assign(static_cast<size_t>(c.total), 0);
      k.have_count = 0;
    }
    std::memcpy(k.values.data() + c.first, c.values.data(), sizeof(float) * c.values.size());
    for (int64_t i = c.first; i < c.first + c.n_values; ++i) {
      k.have_count += k.have[static_cast<size_t>(i)] == 0 ? 1 : 0;
      k.have[static_cast<size_t>(i)] = 1;
    }
    return {};
  }
  if (c.total != capacity_ || c.width != width_) {  // another buffer: forget the old one
    capacity_ = c.total;
    width_ = c.width;
    obs_.clear();
    held_.clear();
  }
  const int64_t rows = c.n_values / c.width;
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t index = c.first + r, slot = index % capacity_;
    if (slot >= static_cast<int64_t>(held_.size())) {
      held_.resize(static_cast<size_t>(slot + 1), -1);
      obs_.resize(static_cast<size_t>(slot + 1) * width_);
    }
    if (held_[static_cast<size_t>(slot)] > index) continue;  // holds a later transition already
    held_[static_cast<size_t>(slot)] = index;
    std::memcpy(obs_.data() + slot * width_, c.values.data() + r * c.width, sizeof(float) * width_);
  }
  return {};
}

LearnerReplica::Missing LearnerReplica::missing(int64_t run_id, int64_t generation, const std::vector<int>& learners,
                                                int64_t added, int64_t capacity, int max_ranges) const {
  Missing m;
  const bool same_run = run_id == run_id_;
  for (int l : learners) {
    const auto k = critics_.find(l);
    if (!same_run || k == critics_.end() || k->second.generation != generation ||
        k->second.have_count != static_cast<int64_t>(k->second.values.size()))
      if (std::find(m.critics.begin(), m.critics.end(), l) == m.critics.end()) m.critics.push_back(l);
  }
  const int64_t oldest = std::max<int64_t>(0, added - capacity);
  auto note = [&](int64_t index) {
    if (!m.observations.empty() && m.observations.back().first + m.observations.back().second == index)
      ++m.observations.back().second;
    else if (static_cast<int>(m.observations.size()) < max_ranges)
      m.observations.emplace_back(index, 1);
  };
  if (!same_run || capacity != capacity_) {
    if (added > oldest) m.observations.emplace_back(oldest, added - oldest);
    return m;
  }
  // The transitions the buffer holds, oldest first: index i sits in slot i % capacity.
  for (int64_t i = oldest; i < added; ++i) {
    const int64_t slot = i % capacity;
    if (slot >= static_cast<int64_t>(held_.size()) || held_[static_cast<size_t>(slot)] != i) {
      if (static_cast<int>(m.observations.size()) == max_ranges &&
          m.observations.back().first + m.observations.back().second != i)
        break;
      note(i);
    }
  }
  return m;
}

}  // namespace qdfleet
