// The work-unit format's exploration scales: written only once a candidate explores, zeros
// for the candidates before it, and refused by well_formed() where they make no sense; and
// the step counts every result of a task with episodes carries; the reply address a unit
// names.
#include "common/wire/work_unit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace qdfleet {
namespace {

TEST(WorkUnit, ExplorationScalesTravelOnlyWhenACandidateExplores) {
  WorkUnitWriter w(1, 0, "", 2);
  const float base[2] = {0.5f, -0.5f};
  w.set_trajectory_chunk_rows(64);
  w.begin(1, 0, 0, 1);
  w.add(0, base, 0, 0, 11);
  w.add(0, base, 0, 0, 12);
  EXPECT_EQ(w.unit().n_exploration, 0);  // an evaluation costs nothing more
  w.add(0, base, 0, 0, 13, 0.1f);
  w.add(0, base, 0, 0, 14);
  const qdwire::eval_batch_t& u = w.unit();
  ASSERT_EQ(u.n_exploration, 4);
  EXPECT_EQ(u.exploration, (std::vector<float>{0, 0, 0.1f, 0}));
  EXPECT_TRUE(well_formed(u));
  // The next unit starts without.
  w.begin(2, 0, 4, 2);
  w.add(0, base, 0, 0, 15);
  EXPECT_EQ(w.unit().n_exploration, 0);
  // A unit whose first candidate explores.
  w.begin(3, 0, 5, 3);
  w.add(0, base, 0, 0, 16, 0.5f);
  w.add(0, base, 0, 0, 17, 0.25f);
  EXPECT_EQ(w.unit().n_exploration, 2);
  EXPECT_EQ(w.unit().exploration, (std::vector<float>{0.5f, 0.25f}));
}

TEST(WorkUnit, MalformedExplorationIsRefused) {
  WorkUnitWriter w(1, 0, "", 1);
  const float base[1] = {0};
  w.set_trajectory_chunk_rows(64);
  w.begin(1, 0, 0, 1);
  w.add(0, base, 0, 0, 1, 0.2f);
  w.add(0, base, 0, 0, 2, 0.3f);
  qdwire::eval_batch_t u = w.unit();
  ASSERT_TRUE(well_formed(u));
  for (float bad : {-0.1f, NAN, INFINITY, work_unit::kMaxExploration * 2}) {
    qdwire::eval_batch_t v = u;
    v.exploration[1] = bad;
    EXPECT_FALSE(well_formed(v)) << bad;
  }
  qdwire::eval_batch_t short_array = u;
  short_array.n_exploration = 1;
  short_array.exploration.resize(1);
  EXPECT_FALSE(well_formed(short_array));
  qdwire::eval_batch_t no_trajectories = u;
  no_trajectories.trajectory_chunk_rows = 0;  // an exploring episode nobody records
  EXPECT_FALSE(well_formed(no_trajectories));
}

TEST(WorkUnit, UnitsNameTheReplyAddressSetBeforeTheyBegin) {
  WorkUnitWriter w(1, 0, "", 1);
  const float base[1] = {0};
  w.set_reply_address("239.255.200.1:8123");
  w.begin(1, 0, 0, 1);
  w.add(0, base, 0, 0, 1);
  qdwire::eval_batch_t u = w.unit();
  EXPECT_EQ(u.reply_address, "239.255.200.1:8123");
  EXPECT_TRUE(well_formed(u));
  w.set_reply_address("");
  w.begin(2, 0, 1, 2);
  w.add(0, base, 0, 0, 2);
  EXPECT_EQ(w.unit().reply_address, "");
  EXPECT_TRUE(well_formed(w.unit()));
  // Where a worker would send its answer: a multicast group and port, nothing else.
  for (const char* bad : {"10.0.0.1:8000", "239.255.200.1", "239.255.200.1:0", "host:80", "239.255.200.1:8000x"}) {
    u.reply_address = bad;
    EXPECT_FALSE(well_formed(u)) << bad;
  }
}

TEST(WorkUnit, ResultsWithoutTrajectoriesCarryStepCountsTheMasterChecks) {
  qdwire::eval_batch_t unit;
  unit.run_id = 1;
  unit.unit_id = 7;
  WorkResult answer(unit, "w");
  answer.resize(3, 2);
  qdwire::eval_result_t& r = answer.message();
  r.valid = {true, false, true};
  EXPECT_FALSE(steps_fit(r, 10));  // none yet
  set_steps(r, {10, 0, 4});
  EXPECT_EQ(r.n_steps, 3);
  EXPECT_EQ(r.terminated, std::vector<int8_t>(3, 0));
  EXPECT_EQ(r.trajectory_chunks, 0);
  EXPECT_TRUE(steps_fit(r, 10));
  EXPECT_FALSE(steps_fit(r, 9));  // 10 steps > an episode of 9
  set_steps(r, {10, 1, 4});       // an invalid candidate ran no counted step
  EXPECT_FALSE(steps_fit(r, 10));
  set_steps(r, {0, 0, 4});  // a valid one ran at least one
  EXPECT_FALSE(steps_fit(r, 10));
  set_steps(r, {10, 0});  // one count short
  EXPECT_FALSE(steps_fit(r, 10));
}

}  // namespace
}  // namespace qdfleet
