// Putting a unit's trajectories together: chunks before or after the result, copies from a
// re-issue, and every kind of bad chunk or result refused for its reason.
#include "master/run/trajectory_assembly.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/wire/work_unit.h"

namespace qdfleet {
namespace {

constexpr int kObs = 2, kAct = 1, kState = 2, kWidth = kObs + kAct + 1 + kState, kRowsPerChunk = 3;
const TrajectoryShape kShape{kObs, kAct, kState};

// A unit of three candidates: 2 steps, invalid, 1 step (terminated): 3 + 0 + 2 = 5 rows.
struct Answer {
  qdwire::eval_result_t result;
  std::vector<qdwire::trajectory_chunk_t> chunks;
};

Answer answer(int64_t unit = 4) {
  qdwire::eval_batch_t u{};
  u.unit_id = unit;
  u.run_id = 1;
  WorkResult w(u, "w");
  w.resize(3, 1);
  qdwire::eval_result_t& r = w.message();
  r.fitness = {1.0, 0.0, 2.0};
  r.descriptors = {0.1, 0.0, 0.2};
  r.valid = {true, false, true};
  std::vector<float> rows;
  for (int i = 0; i < 5 * kWidth; ++i) rows.push_back(static_cast<float>(i));
  Answer a;
  a.chunks = make_trajectory_chunks(r, {2, 0, 1}, {0, 0, 1}, kShape, rows, kRowsPerChunk);
  a.result = r;
  return a;
}

TrajectoryAssembly assembly() { return TrajectoryAssembly(kShape, 10, kRowsPerChunk); }

TEST(TrajectoryAssembly, ChunksAreCutAtTheUnitsRowCount) {
  const Answer a = answer();
  ASSERT_EQ(a.chunks.size(), 2u);
  EXPECT_EQ(a.result.trajectory_chunks, 2);
  EXPECT_EQ(a.chunks[0].n_values, 3 * kWidth);
  EXPECT_EQ(a.chunks[1].n_values, 2 * kWidth);
  EXPECT_TRUE(trajectories_fit(a.result, 10, kRowsPerChunk));
  EXPECT_FALSE(trajectories_fit(a.result, 1, kRowsPerChunk));  // 2 steps > an episode of 1
}

TEST(TrajectoryAssembly, WholeInAnyOrderAndSplitIntoCandidates) {
  for (int order = 0; order < 3; ++order) {
    const Answer a = answer();
    TrajectoryAssembly t = assembly();
    if (order == 0) {
      EXPECT_EQ(t.add_result(a.result, 100), "");
    }
    EXPECT_EQ(t.add_chunk(a.chunks[1], 10), "");
    if (order == 1) {
      EXPECT_EQ(t.add_result(a.result, 100), "");
    }
    EXPECT_FALSE(t.complete(4));
    EXPECT_EQ(t.add_chunk(a.chunks[0], 10), "");
    if (order == 2) {
      EXPECT_FALSE(t.complete(4));
      EXPECT_EQ(t.add_result(a.result, 100), "");
    }
    ASSERT_TRUE(t.complete(4));
    const TrajectoryAssembly::Whole whole = t.take(4);
    const std::vector<Trajectory>& tr = whole.trajectories;
    EXPECT_EQ(whole.encoded_bytes, 120u);
    ASSERT_EQ(tr.size(), 3u);
    EXPECT_EQ(tr[0].steps(), 2);
    EXPECT_EQ(tr[1].steps(), 0);
    EXPECT_EQ(tr[2].steps(), 1);
    EXPECT_TRUE(tr[2].terminated);
    // Row r of the stream holds r * width ... : candidate 0 is rows 0-2, candidate 2 rows 3-4.
    EXPECT_EQ(tr[0].obs(0, 0), 0.0f);
    EXPECT_EQ(tr[0].actions(0, 1), 1 * kWidth + kObs);
    EXPECT_EQ(tr[0].rewards[1], 1 * kWidth + kObs + kAct);
    EXPECT_EQ(tr[0].obs(1, 2), 2 * kWidth + 1);
    EXPECT_EQ(tr[0].states(1, 1), 1 * kWidth + kObs + kAct + 1 + 1);
    EXPECT_EQ(tr[0].states(0, 2), 2 * kWidth + kObs + kAct + 1);  // the last state's
    EXPECT_EQ(tr[2].obs(0, 0), 3 * kWidth);
    EXPECT_EQ(tr[2].obs(0, 1), 4 * kWidth);
    EXPECT_EQ(t.units_held(), 0u);
  }
}

TEST(TrajectoryAssembly, CopiesFromAReissueCompleteTheUnitOnce) {
  const Answer first = answer(), second = answer();
  TrajectoryAssembly t = assembly();
  EXPECT_EQ(t.add_chunk(first.chunks[0], 10), "");
  EXPECT_EQ(t.add_chunk(second.chunks[0], 10), "");  // the same chunk again: kept once
  EXPECT_EQ(t.add_result(second.result, 100), "");
  EXPECT_EQ(t.add_result(first.result, 100), "");    // a second result: the first is kept
  EXPECT_EQ(t.add_chunk(second.chunks[1], 10), "");
  ASSERT_TRUE(t.complete(4));
  EXPECT_EQ(t.take(4).encoded_bytes, 120u);
}

TEST(TrajectoryAssembly, RefusesBadChunksForTheirReason) {
  TrajectoryAssembly t = assembly();
  const Answer a = answer();
  qdwire::trajectory_chunk_t c = a.chunks[0];
  c.values[5] = std::nanf("");
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory with non-finite values");
  c = a.chunks[0];
  c.values[1] = INFINITY;
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory with non-finite values");
  c = a.chunks[0];
  c.obs_dim = 3;
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory chunk of the wrong shape");
  c = a.chunks[0];
  c.state_dim = 1;
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory chunk of the wrong shape");
  c = a.chunks[0];
  c.values.pop_back();
  c.n_values -= 1;
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory chunk of the wrong shape");
  c = a.chunks[0];
  c.values.resize(4 * kWidth);  // more rows than a chunk holds
  c.n_values = 4 * kWidth;
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory chunk of the wrong shape");
  // Once the result is in, a chunk must have its exact length and place.
  EXPECT_EQ(t.add_result(a.result, 100), "");
  c = a.chunks[1];
  c.chunk = 2;  // past the stream
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory of the wrong length");
  c = a.chunks[0];
  c.values.resize(2 * kWidth);
  c.n_values = 2 * kWidth;
  EXPECT_EQ(t.add_chunk(c, 10), "trajectory of the wrong length");
  EXPECT_FALSE(t.complete(4));
  // The genuine chunks still complete the unit.
  EXPECT_EQ(t.add_chunk(a.chunks[0], 10), "");
  EXPECT_EQ(t.add_chunk(a.chunks[1], 10), "");
  EXPECT_TRUE(t.complete(4));
}

TEST(TrajectoryAssembly, RefusesResultsWhoseStepsCannotBeTheUnits) {
  auto refused = [](qdwire::eval_result_t r) {
    TrajectoryAssembly t = assembly();
    return t.add_result(r, 1);
  };
  qdwire::eval_result_t r = answer().result;
  r.steps[1] = 3;  // an invalid candidate with steps
  EXPECT_EQ(refused(r), "trajectory of the wrong length");
  r = answer().result;
  r.steps[0] = 0;  // a valid one without
  EXPECT_EQ(refused(r), "trajectory of the wrong length");
  r = answer().result;
  r.steps[0] = 11;  // longer than an episode
  EXPECT_EQ(refused(r), "trajectory of the wrong length");
  r = answer().result;
  r.trajectory_chunks = 3;
  EXPECT_EQ(refused(r), "trajectory of the wrong length");
  r = answer().result;
  r.n_steps = 2;
  r.steps.pop_back();
  r.terminated.pop_back();
  EXPECT_EQ(refused(r), "trajectory of the wrong length");
}

TEST(TrajectoryAssembly, ChunksThatCameFirstAndDoNotFitTheResultAreDropped) {
  TrajectoryAssembly t = assembly();
  const Answer a = answer();
  qdwire::trajectory_chunk_t c = a.chunks[1];
  c.values.resize(3 * kWidth);  // a full chunk where the stream's last is 2 rows
  c.n_values = 3 * kWidth;
  EXPECT_EQ(t.add_chunk(c, 10), "");  // cannot be judged yet
  EXPECT_EQ(t.add_result(a.result, 100), "");
  EXPECT_EQ(t.dropped_chunks(), 1u);
  EXPECT_EQ(t.add_chunk(a.chunks[0], 10), "");
  EXPECT_FALSE(t.complete(4));
  EXPECT_EQ(t.add_chunk(a.chunks[1], 10), "");
  EXPECT_TRUE(t.complete(4));
}

}  // namespace
}  // namespace qdfleet
