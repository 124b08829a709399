#include "master/run/fleet_routes.h"

#include <gtest/gtest.h>

namespace qdfleet {
namespace {

constexpr int64_t kRun = 77;
const char* kA = "239.255.130.4:8000";
const char* kB = "239.255.140.9:8100";

TEST(RouteTable, AWorkerThatReportsAUnitSentToItsAddressKeepsIt) {
  RouteTable t(kRun);
  EXPECT_FALSE(t.heard("w", kA, 0, 0, 0.0));
  EXPECT_EQ(t.address_for("w"), kA);
  t.sent("w", 1, 0.1);
  t.sent("w", 2, 0.2);  // only the first unit sent there is watched
  EXPECT_FALSE(t.heard("w", kA, kRun, 1, 0.5));
  // Confirmed: later reports, however old their sequence numbers, never move it.
  EXPECT_FALSE(t.heard("w", kA, kRun, 1, 100.0));
  EXPECT_EQ(t.address_for("w"), kA);
}

TEST(RouteTable, AWorkerThatReceivedNothingThereMovesToTheSharedGroupOnce) {
  RouteTable t(kRun);
  t.heard("w", kA, 0, 0, 0.0);
  t.sent("w", 3, 1.0);
  EXPECT_FALSE(t.heard("w", kA, kRun, 2, 2.0));  // too early to tell
  EXPECT_FALSE(t.heard("w", kA, kRun, 2, 3.9));
  EXPECT_TRUE(t.heard("w", kA, kRun, 2, 4.0));   // kConfirmSeconds after the unit went out
  EXPECT_EQ(t.address_for("w"), "");
  EXPECT_FALSE(t.heard("w", kA, kRun, 2, 5.0));  // said once
  t.sent("w", 9, 5.0);
  EXPECT_EQ(t.address_for("w"), "");
  // A later unit reported (it came on the shared group) does not bring it back.
  EXPECT_FALSE(t.heard("w", kA, kRun, 9, 6.0));
  EXPECT_EQ(t.address_for("w"), "");
}

TEST(RouteTable, ReportsOfAnotherRunDoNotConfirm) {
  RouteTable t(kRun);
  t.heard("w", kA, 0, 0, 0.0);
  t.sent("w", 1, 0.0);
  EXPECT_TRUE(t.heard("w", kA, kRun + 1, 50, 3.0));  // its sequence numbers are another run's
}

TEST(RouteTable, ANewAddressStartsOverAndNoneMeansTheSharedGroup) {
  RouteTable t(kRun);
  t.heard("w", kA, 0, 0, 0.0);
  t.sent("w", 1, 0.0);
  EXPECT_TRUE(t.heard("w", kA, kRun, 0, 3.0));
  EXPECT_FALSE(t.heard("w", kB, kRun, 0, 4.0));  // restarted elsewhere
  EXPECT_EQ(t.address_for("w"), kB);
  t.sent("w", 2, 4.0);
  EXPECT_FALSE(t.heard("w", kB, kRun, 2, 4.5));
  EXPECT_FALSE(t.heard("w", "", kRun, 2, 5.0));  // --shared-group-only
  EXPECT_EQ(t.address_for("w"), "");
  t.sent("w", 3, 5.0);
  EXPECT_FALSE(t.heard("w", "", kRun, 0, 50.0));  // nothing to watch
  EXPECT_EQ(t.address_for("unknown"), "");
}

TEST(RouteTable, SilentWorkersAreForgottenAndUseSharedMovesQuietly) {
  RouteTable t(kRun);
  t.heard("old", kA, 0, 0, 0.0);
  t.heard("new", kB, 0, 0, 59.0);
  EXPECT_TRUE(t.routes_to(kA));
  t.forget_silent(61.0);
  EXPECT_FALSE(t.routes_to(kA));
  EXPECT_EQ(t.address_for("old"), "");
  EXPECT_TRUE(t.routes_to(kB));
  t.use_shared("new");
  EXPECT_FALSE(t.routes_to(kB));
  EXPECT_EQ(t.address_for("new"), "");
}

TEST(RouteTable, AnswersHeardOnTheReplyAddressKeepIt) {
  RouteTable t(kRun);
  t.heard("w", kA, kRun, 0, 0.0);
  EXPECT_TRUE(t.replies_to_master("w"));
  EXPECT_FALSE(t.heard_replies("w", 0, 0.0));
  EXPECT_FALSE(t.heard_replies("w", 10, 1.0));  // sent, not heard yet: the clock starts
  t.heard_reply("w");
  EXPECT_FALSE(t.heard_replies("w", 50, 100.0));
  EXPECT_TRUE(t.replies_to_master("w"));
}

TEST(RouteTable, AnswersNeverHeardMoveToTheSharedGroupOnce) {
  RouteTable t(kRun);
  t.heard("w", kA, kRun, 0, 0.0);
  // Answers it sent for another master before this one heard of it do not count.
  EXPECT_FALSE(t.heard_replies("w", 100, 0.0));
  EXPECT_FALSE(t.heard_replies("w", 100 + RouteTable::kMinUnheardReplies - 1, 10.0));  // too few
  EXPECT_FALSE(t.heard_replies("w", 100 + RouteTable::kMinUnheardReplies, 11.0));
  EXPECT_FALSE(t.heard_replies("w", 120, 11.0 + RouteTable::kConfirmSeconds - 0.1));
  EXPECT_TRUE(t.heard_replies("w", 130, 11.0 + RouteTable::kConfirmSeconds));
  EXPECT_FALSE(t.replies_to_master("w"));
  EXPECT_FALSE(t.heard_replies("w", 140, 20.0));  // said once
  t.heard_reply("w");  // a late one does not bring it back
  EXPECT_FALSE(t.replies_to_master("w"));
  // Its units still go to its own address: the two directions are separate.
  EXPECT_EQ(t.address_for("w"), kA);
}

TEST(RouteTable, AWorkerRestartedWithAnotherAddressStartsItsRepliesOver) {
  RouteTable t(kRun);
  t.heard("w", kA, kRun, 0, 0.0);
  t.heard_replies("w", 0, 0.0);
  t.heard_replies("w", 10, 1.0);
  EXPECT_TRUE(t.heard_replies("w", 10, 1.0 + RouteTable::kConfirmSeconds));
  t.heard("w", kB, kRun, 0, 5.0);
  EXPECT_TRUE(t.replies_to_master("w"));
}

}  // namespace
}  // namespace qdfleet
