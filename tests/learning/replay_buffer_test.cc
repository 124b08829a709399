#include "common/learning/replay_buffer.h"

#include <gtest/gtest.h>

namespace qdfleet {
namespace {

// A trajectory of `steps` steps whose values encode (tag, step): obs = tag * 100 + t.
Trajectory numbered(int tag, int steps, bool terminated, int obs_dim = 2, int action_dim = 1) {
  Trajectory t;
  t.obs.resize(obs_dim, steps + 1);
  t.actions.resize(action_dim, steps);
  t.rewards.resize(steps);
  for (int s = 0; s <= steps; ++s) t.obs.col(s).setConstant(static_cast<float>(tag * 100 + s));
  for (int s = 0; s < steps; ++s) {
    t.actions.col(s).setConstant(static_cast<float>(-(tag * 100 + s)));
    t.rewards[s] = static_cast<float>(tag + 0.5 * s);
  }
  t.terminated = terminated;
  return t;
}

// The same with a state descriptor of 2 values per state: (tag, step) itself.
Trajectory with_states(int tag, int steps, bool terminated) {
  Trajectory t = numbered(tag, steps, terminated);
  t.states.resize(2, steps + 1);
  for (int s = 0; s <= steps; ++s) t.states.col(s) << static_cast<float>(tag), static_cast<float>(s);
  return t;
}

TEST(ReplayBuffer, StoresTransitionsInOrderWithNextObservationAndDone) {
  ReplayBuffer b(100, 2, 1);
  b.add(numbered(1, 3, true));
  b.add(numbered(2, 2, false));
  ASSERT_EQ(b.size(), 5);
  const TransitionBatch t2 = b.at(2);  // last step of the terminated episode
  EXPECT_EQ(t2.obs(0, 0), 102);
  EXPECT_EQ(t2.next_obs(1, 0), 103);
  EXPECT_EQ(t2.actions(0, 0), -102);
  EXPECT_EQ(t2.rewards[0], 2.0f);
  EXPECT_EQ(t2.dones[0], 1.0f);
  EXPECT_EQ(b.at(1).dones[0], 0.0f);
  const TransitionBatch t4 = b.at(4);  // last step of the truncated one: no done
  EXPECT_EQ(t4.obs(0, 0), 201);
  EXPECT_EQ(t4.next_obs(0, 0), 202);
  EXPECT_EQ(t4.dones[0], 0.0f);
}

TEST(ReplayBuffer, KeepsTheStateDescriptorOfEachTransitionsState) {
  ReplayBuffer b(100, 2, 1, 2);
  b.add(with_states(1, 3, true));
  b.add(with_states(2, 2, false));
  const TransitionBatch t = b.at(4);
  EXPECT_EQ(t.states(0, 0), 2.0f);
  EXPECT_EQ(t.states(1, 0), 1.0f);  // of obs (step 1), not of next_obs
  EXPECT_EQ(t.obs(0, 0), 201);
  const TransitionBatch s = b.sample(32, 5);
  for (int j = 0; j < 32; ++j) EXPECT_EQ(s.obs(0, j), s.states(0, j) * 100 + s.states(1, j));
  EXPECT_THROW(b.add(numbered(3, 2, false)), std::invalid_argument);  // no state descriptors
  ReplayBuffer c(100, 2, 1, 2);
  c.load(b.save());
  EXPECT_EQ(c.save(), b.save());
  ReplayBuffer no_states(100, 2, 1);
  EXPECT_THROW(no_states.load(b.save()), std::runtime_error);
}

TEST(ReplayBuffer, LoadsABufferSavedBeforeStateDescriptorsWithZeros) {
  // Version 1: magic "qdrbuf1", capacity, obs, action, size, added, then rows of
  // obs, action, reward, next obs, done.
  const int64_t header[5] = {10, 2, 1, 2, 2};
  std::string v1("qdrbuf1", 8);
  v1.append(reinterpret_cast<const char*>(header), sizeof(header));
  const float rows[2][7] = {{1, 1, -1, 0.5f, 2, 2, 0}, {2, 2, -2, 1.5f, 3, 3, 1}};
  v1.append(reinterpret_cast<const char*>(rows), sizeof(rows));
  ReplayBuffer b(10, 2, 1, 2);
  b.load(v1);
  ASSERT_EQ(b.size(), 2);
  const TransitionBatch t = b.at(1);
  EXPECT_EQ(t.obs(1, 0), 2.0f);
  EXPECT_EQ(t.rewards[0], 1.5f);
  EXPECT_EQ(t.next_obs(0, 0), 3.0f);
  EXPECT_EQ(t.dones[0], 1.0f);
  EXPECT_EQ(t.states(0, 0), 0.0f);
  EXPECT_EQ(t.states(1, 0), 0.0f);
  v1.pop_back();
  EXPECT_THROW(b.load(v1), std::runtime_error);
}

TEST(ReplayBuffer, WrapsAroundOverwritingTheOldest) {
  ReplayBuffer b(4, 2, 1);
  b.add(numbered(1, 3, false));  // slots 0..2
  b.add(numbered(2, 3, false));  // slot 3, then 0, 1
  EXPECT_EQ(b.size(), 4);
  EXPECT_EQ(b.added(), 6);
  EXPECT_EQ(b.at(0).obs(0, 0), 201);
  EXPECT_EQ(b.at(1).obs(0, 0), 202);
  EXPECT_EQ(b.at(2).obs(0, 0), 102);
  EXPECT_EQ(b.at(3).obs(0, 0), 200);
}

TEST(ReplayBuffer, SamplesAreAPureFunctionOfKeyAndContents) {
  ReplayBuffer a(50, 2, 1), b(50, 2, 1);
  for (int i = 0; i < 5; ++i) {
    a.add(numbered(i, 7, i % 2 == 0));
    b.add(numbered(i, 7, i % 2 == 0));
  }
  const TransitionBatch x = a.sample(64, 99), y = b.sample(64, 99), z = a.sample(64, 100);
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.rewards, y.rewards);
  EXPECT_NE(x.obs, z.obs);
  // Every sampled row is a stored transition: next obs is obs + 1 within an episode.
  for (int j = 0; j < 64; ++j) EXPECT_EQ(x.next_obs(0, j), x.obs(0, j) + 1);
}

TEST(ReplayBuffer, UniformOverTheStoredTransitions) {
  ReplayBuffer b(10, 2, 1);
  b.add(numbered(0, 10, false));
  std::vector<int> hits(10, 0);
  const TransitionBatch s = b.sample(20000, 7);
  for (int j = 0; j < s.size(); ++j) ++hits[static_cast<int>(s.obs(0, j))];
  for (int h : hits) EXPECT_NEAR(h, 2000, 200);
}

TEST(ReplayBuffer, SavesAndLoadsExactly) {
  ReplayBuffer a(6, 2, 1);
  a.add(numbered(1, 4, true));
  a.add(numbered(2, 4, false));
  ReplayBuffer b(6, 2, 1);
  b.load(a.save());
  EXPECT_EQ(b.size(), a.size());
  EXPECT_EQ(b.added(), a.added());
  EXPECT_EQ(b.save(), a.save());
  ReplayBuffer other(7, 2, 1);
  EXPECT_THROW(other.load(a.save()), std::runtime_error);
  std::string cut = a.save();
  cut.pop_back();
  EXPECT_THROW(b.load(cut), std::runtime_error);
}

TEST(ReplayBuffer, TransitionsSavedSinceAPointAppendToTheBufferOfThatPoint) {
  // Through the ring's wrap: a copy of the buffer as it was, given what was added since,
  // holds what the buffer holds, to the byte.
  for (int64_t capacity : {5, 9, 40}) {
    ReplayBuffer live(capacity, 2, 1, 2);
    std::vector<std::string> saved;
    std::vector<int64_t> added;
    for (int tag = 1; tag <= 6; ++tag) {
      saved.push_back(live.save());
      added.push_back(live.added());
      live.add(with_states(tag, 3, tag % 2 == 0));
    }
    for (size_t k = 0; k < saved.size(); ++k) {
      if (added[k] < live.added() - capacity) {
        EXPECT_THROW(live.save_since(added[k]), std::out_of_range) << capacity << " " << k;
        continue;
      }
      ReplayBuffer copy(capacity, 2, 1, 2);
      copy.load(saved[k]);
      copy.append(live.save_since(added[k]));
      EXPECT_EQ(copy.save(), live.save()) << capacity << " " << k;
      EXPECT_EQ(copy.sample(7, 99).obs, live.sample(7, 99).obs);
    }
  }
  ReplayBuffer live(10, 2, 1);
  live.add(numbered(1, 4, false));
  const std::string since2 = live.save_since(2);
  EXPECT_THROW(live.save_since(5), std::out_of_range);
  // Appended only to a buffer that has had exactly the first transition's index added, of
  // its shape, and whole; a refused append changes nothing.
  ReplayBuffer empty(10, 2, 1);
  const std::string before = empty.save();
  EXPECT_THROW(empty.append(since2), std::runtime_error);
  ReplayBuffer wide(10, 3, 1);
  EXPECT_THROW(wide.append(live.save_since(4)), std::runtime_error);
  ReplayBuffer two(10, 2, 1);
  two.add(numbered(1, 2, false));
  std::string cut = since2;
  cut.pop_back();
  EXPECT_THROW(two.append(cut), std::runtime_error);
  EXPECT_THROW(two.append("not transitions"), std::runtime_error);
  EXPECT_EQ(empty.save(), before);
  two.append(since2);
  EXPECT_EQ(two.save(), live.save());
}

TEST(ReplayBuffer, RejectsWrongShapesAndEmptySampling) {
  ReplayBuffer b(10, 3, 1);
  EXPECT_THROW(b.sample(1, 1), std::logic_error);
  EXPECT_THROW(b.add(numbered(0, 2, false)), std::invalid_argument);  // obs_dim 2
  EXPECT_THROW(ReplayBuffer(0, 1, 1), std::invalid_argument);
}

}  // namespace
}  // namespace qdfleet
