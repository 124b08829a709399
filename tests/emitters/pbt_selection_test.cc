// PBT's population update against a hand trace: who is replaced, by whom, and the counts a
// population can hold.
// ctest: qdfleet_emitters
#include "master/emitters/pbt_selection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {
namespace {

TEST(PbtSelection, TheWorstCopyTheBestAndArchiveSamplesReplaceTheMiddle) {
  // Ten agents; the sixth's evaluation was invalid, so it ranks lowest:
  //   ranks (ascending): agent 5 (NaN), 1 (1), 6 (2), 3 (3), 8 (4), 0 (5), 9 (6), 4 (7), 7 (8), 2 (9).
  const std::vector<double> fitness = {5, 1, 9, 3, 7, NAN, 2, 8, 4, 6};
  const PbtCounts counts = pbt_counts(10, 0.2, 0.2, 0.4, "emitter.pbt_me");
  ASSERT_EQ(counts.worst, 2);
  ASSERT_EQ(counts.best, 2);
  ASSERT_EQ(counts.from_archive, 4);
  Rng rng(77);
  const PbtPlan plan = pbt_plan(fitness, counts, rng);
  // The draws, in the documented order: a source for each worst agent among the best two
  // ranks (agents 7, 2), then a partial shuffle of the middle (agents 6, 3, 8, 0, 9, 4).
  Rng by_hand(77);
  const int best[2] = {7, 2};
  const int source1 = best[by_hand.index(2)], source2 = best[by_hand.index(2)];
  ASSERT_EQ(plan.copies.size(), 2u);
  EXPECT_EQ(plan.copies[0], std::make_pair(5, source1));
  EXPECT_EQ(plan.copies[1], std::make_pair(1, source2));
  std::vector<int> middle = {6, 3, 8, 0, 9, 4};
  std::vector<int> expected;
  for (int j = 0; j < 4; ++j) {
    const size_t pick = j + by_hand.index(middle.size() - j);
    std::swap(middle[j], middle[pick]);
    expected.push_back(middle[j]);
  }
  EXPECT_EQ(plan.from_archive, expected);
  // Whatever the draws: distinct middle agents, never a worst or a best one.
  const std::set<int> distinct(plan.from_archive.begin(), plan.from_archive.end());
  EXPECT_EQ(distinct.size(), 4u);
  for (int a : plan.from_archive) EXPECT_TRUE(a != 5 && a != 1 && a != 7 && a != 2) << a;
}

TEST(PbtSelection, TiesRankByIndexAndAnotherKeyDrawsOtherwise) {
  const std::vector<double> flat(8, 1.0);
  const PbtCounts counts = pbt_counts(8, 0.25, 0.25, 0, "emitter.pbt");
  Rng a(1), b(1);
  const PbtPlan p = pbt_plan(flat, counts, a), q = pbt_plan(flat, counts, b);
  EXPECT_EQ(p.copies, q.copies);
  ASSERT_EQ(p.copies.size(), 2u);
  EXPECT_EQ(p.copies[0].first, 0);  // equal fitness: the lower index ranks lower
  EXPECT_EQ(p.copies[1].first, 1);
  for (const auto& c : p.copies) EXPECT_TRUE(c.second == 6 || c.second == 7);
  EXPECT_TRUE(p.from_archive.empty());
}

TEST(PbtSelection, CountsThePopulationCannotHoldAreConfigErrors) {
  auto message = [](int p, double worst, double best, double archive) {
    try {
      pbt_counts(p, worst, best, archive, "emitter.pbt_me");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(5, 0.4, 0.1, 0).find("emitter.pbt_me.best_fraction leaves no agent to copy"), std::string::npos);
  EXPECT_NE(message(10, 0.6, 0.5, 0).find("worst_fraction + best_fraction"), std::string::npos);
  EXPECT_NE(message(10, 0.4, 0.4, 0.4).find("archive_fraction replaces 4 agents, more than the 2"), std::string::npos);
  EXPECT_NE(message(10, -0.1, 0.1, 0).find("emitter.pbt_me.worst_fraction must be in [0, 1]"), std::string::npos);
  EXPECT_EQ(message(80, 0.2, 0.1, 0.4), "");  // Table 2
  EXPECT_EQ(message(80, 0.4, 0.1, 0), "");    // Table 1
  const PbtCounts t2 = pbt_counts(80, 0.2, 0.1, 0.4, "x");
  EXPECT_EQ(t2.worst, 16);
  EXPECT_EQ(t2.best, 8);
  EXPECT_EQ(t2.from_archive, 32);
}

}  // namespace
}  // namespace qdfleet
