// A worker's copy of what policy-gradient variation needs from the master's learners
// (proto/lcm/learner_chunk_t.lcm): each learner's first critic for the latest generation
// published, and the observations of the replay buffer's transitions, kept in the buffer's
// own ring layout (slot = transition index % capacity), so a slot holds here what it holds
// in the master's buffer once every chunk up to that point has arrived. missing() says what
// a unit needs that is not here yet. Not thread-safe: the worker guards it with a lock.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "qdwire/learner_chunk_t.hpp"

namespace qdfleet {

class LearnerReplica {
 public:
  // Most floats of observations held (1 GiB): a larger buffer stays the master's to use.
  static constexpr int64_t kMaxObservationFloats = int64_t{1} << 28;
  static constexpr int kMaxLearners = 8;

  // Takes a chunk; a chunk of another run starts the replica afresh. Returns why it refused
  // one that is inconsistent (empty when taken): nothing is changed then.
  std::string add(const qdwire::learner_chunk_t& chunk);

  struct Missing {
    std::vector<std::pair<int64_t, int64_t>> observations;  // (first, count) transition ranges
    std::vector<int> critics;                               // learners without a whole critic
    bool empty() const { return observations.empty() && critics.empty(); }
  };
  // What a unit of run `run_id` needs and lacks: the critics of `learners` for `generation`
  // and the observations of a buffer of `capacity` that has had `added` transitions (at
  // most max_ranges ranges, the earliest).
  Missing missing(int64_t run_id, int64_t generation, const std::vector<int>& learners, int64_t added,
                  int64_t capacity, int max_ranges) const;

  // A learner's critic (whole, as missing() found it) and its parameter count.
  const float* critic(int learner) const { return critics_.at(learner).values.data(); }
  int64_t critic_size(int learner) const { return static_cast<int64_t>(critics_.at(learner).values.size()); }
  // The observation (width() floats) held in a ring slot.
  const float* observation(int64_t slot) const { return obs_.data() + slot * width_; }
  int width() const { return width_; }

 private:
  int64_t run_id_ = 0;
  int64_t capacity_ = 0;
  int width_ = 0;
  std::vector<float> obs_;     // slot-major, grown as slots arrive
  std::vector<int64_t> held_;  // the transition index each slot holds, -1 for none
  struct Critic {
    int64_t generation = -1;
    std::vector<float> values;
    std::vector<uint8_t> have;
    int64_t have_count = 0;
  };
  std::map<int, Critic> critics_;
};

}  // namespace qdfleet
