#include <gtest/gtest.h>

#include <cmath>

#include "master/run/scheduler.h"

namespace qdfleet {
namespace {

constexpr int64_t kRun = 77;

std::vector<UnitSpan> units(int64_t first_id, int n, int size = 10) {
  std::vector<UnitSpan> out;
  for (int i = 0; i < n; ++i) out.push_back({first_id + i, i * size, size});
  return out;
}

TEST(Scheduler, GrantsExactlyTheReportedCredit) {
  Scheduler s({2.0, 10.0, 4.0}, kRun);
  s.enqueue(units(1, 5));
  s.on_credit("w", 0, 2, 0, 1, 0.0);
  auto a = s.assign(0.0);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].worker_seq, 1);
  EXPECT_EQ(a[1].worker_seq, 2);
  // The same report again (e.g. a heartbeat) must not grant more: 2 units are in transit.
  s.on_credit("w", 0, 2, 0, 1, 0.1);
  EXPECT_TRUE(s.assign(0.1).empty());
  // The worker received both and still has 1 slot free.
  s.on_credit("w", kRun, 1, 2, 1, 0.2);
  EXPECT_EQ(s.assign(0.2).size(), 1u);
}

TEST(Scheduler, FirstResultWinsAndLaterOnesAreDuplicates) {
  Scheduler s({2.0, 10.0, 4.0}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  EXPECT_EQ(s.on_result(1, "a", 0.01, 0.1), Scheduler::Outcome::kAccepted);
  EXPECT_EQ(s.on_result(1, "a", 0.01, 0.2), Scheduler::Outcome::kDuplicate);
  EXPECT_EQ(s.on_result(99, "a", 0.01, 0.2), Scheduler::Outcome::kUnknown);
  EXPECT_EQ(s.duplicates(), 1u);
  EXPECT_EQ(s.unknown(), 1u);
  EXPECT_TRUE(s.generation_done());
}

TEST(Scheduler, ExpiredLeaseGoesToAnotherWorkerAndTheLateAnswerIsADuplicate) {
  Scheduler s({1.0, 10.0, 100.0}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  EXPECT_EQ(s.expire(0.5), 0);
  EXPECT_EQ(s.expire(1.5), 1);  // lease floor 1 s
  EXPECT_EQ(s.reissued(), 1u);
  s.on_credit("b", 0, 1, 0, 1, 1.5);
  auto a = s.assign(1.5);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].worker_id, "b");
  EXPECT_EQ(s.on_result(1, "b", 0.01, 1.6), Scheduler::Outcome::kAccepted);
  EXPECT_EQ(s.on_result(1, "a", 0.01, 1.7), Scheduler::Outcome::kDuplicate);
}

TEST(Scheduler, LateOriginalAnswerCancelsTheQueuedCopy) {
  Scheduler s({1.0, 10.0, 100.0}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  EXPECT_EQ(s.expire(2.0), 1);
  EXPECT_EQ(s.queued(), 1);
  EXPECT_EQ(s.on_result(1, "a", 0.01, 2.1), Scheduler::Outcome::kAccepted);
  EXPECT_EQ(s.queued(), 0);
  EXPECT_TRUE(s.generation_done());
}

TEST(Scheduler, SilentWorkerIsForgottenAndItsUnitsReissuedAtOnce) {
  Scheduler s({100.0, 10.0, 3.0}, kRun);
  s.enqueue(units(1, 2));
  s.on_credit("a", 0, 2, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 2u);
  s.on_credit("b", 0, 2, 0, 1, 3.5);
  EXPECT_EQ(s.expire(3.5), 2);  // a silent for 3.5 s > 3 s, long before its lease ends
  EXPECT_EQ(s.workers_alive(), 1);
  EXPECT_EQ(s.assign(3.5).size(), 2u);
}

TEST(Scheduler, TimeTheMasterCouldNotListenIsExcused) {
  // A 10 s emitter call: neither the worker's silence nor the lease counts it.
  Scheduler s({1.0, 10.0, 3.0}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  s.not_listening_for(10.0);
  EXPECT_EQ(s.expire(10.5), 0);
  EXPECT_EQ(s.workers_alive(), 1);
  // Past the excused time the usual rules hold: the lease (1 s) runs out first.
  EXPECT_EQ(s.expire(11.2), 1);
  EXPECT_EQ(s.reissued_lease_expired(), 1u);
  EXPECT_EQ(s.expire(13.5), 0);
  EXPECT_EQ(s.workers_alive(), 0);  // silent for 3.5 s of listening
}

TEST(Scheduler, ReissuesAreCountedByCause) {
  // Leases of 1 s run out while both workers are heard: lease expiries.
  Scheduler s({1.0, 10.0, 3.0}, kRun);
  s.enqueue(units(1, 3));
  s.on_credit("a", 0, 2, 0, 1, 0.0);
  s.on_credit("b", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 3u);
  s.on_credit("a", 0, 0, 0, 1, 1.5);
  s.on_credit("b", 0, 0, 0, 1, 1.5);
  EXPECT_EQ(s.expire(1.5), 3);
  EXPECT_EQ(s.reissued_lease_expired(), 3u);
  EXPECT_EQ(s.reissued_worker_lost(), 0u);
  EXPECT_EQ(s.workers_lost(), 0u);
  // A worker silent past worker_timeout_s, long before its leases end: a lost worker.
  Scheduler t({100.0, 10.0, 3.0}, kRun);
  t.enqueue(units(1, 2));
  t.on_credit("a", 0, 2, 0, 1, 0.0);
  ASSERT_EQ(t.assign(0.0).size(), 2u);
  t.on_credit("b", 0, 2, 0, 1, 3.5);
  EXPECT_EQ(t.expire(3.5), 2);
  EXPECT_EQ(t.workers_lost(), 1u);
  EXPECT_EQ(t.reissued_worker_lost(), 2u);
  EXPECT_EQ(t.reissued_lease_expired(), 0u);
  EXPECT_EQ(t.reissued(), 2u);
}

TEST(Scheduler, LeaseGrowsWithTheMeanUnitTime) {
  // Lease = max(floor 1 s, factor 3 x mean unit time): units taking 2 s get 6 s.
  Scheduler s({1.0, 3.0, 100.0}, kRun);
  s.enqueue(units(1, 3));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  EXPECT_EQ(s.on_result(1, "a", 2.0, 2.0), Scheduler::Outcome::kAccepted);
  s.on_credit("a", kRun, 1, 1, 1, 2.0);
  ASSERT_EQ(s.assign(2.0).size(), 1u);
  EXPECT_EQ(s.expire(2.0 + 5.9), 0);  // within 3 x 2 s
  EXPECT_EQ(s.expire(2.0 + 6.1), 1);
}

TEST(Scheduler, LostUnitIsWrittenOffWhenALaterOneArrives) {
  Scheduler s({100.0, 10.0, 100.0}, kRun);
  s.enqueue(units(1, 3));
  s.on_credit("a", 0, 2, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 2u);  // seq 1 (lost), seq 2
  // The worker got only seq 2 and has one slot free: in transit = 2 - 2 = 0.
  s.on_credit("a", kRun, 1, 2, 1, 0.1);
  EXPECT_EQ(s.assign(0.1).size(), 1u);
}

TEST(Scheduler, RoundRobinSharesUnitsBetweenEqualWorkers) {
  Scheduler s({2.0, 10.0, 4.0}, kRun);
  s.enqueue(units(1, 4));
  s.on_credit("a", 0, 4, 0, 1, 0.0);
  s.on_credit("b", 0, 4, 0, 1, 0.0);
  int to_a = 0;
  for (const auto& x : s.assign(0.0)) to_a += x.worker_id == "a";
  EXPECT_EQ(to_a, 2);
}

TEST(Scheduler, FailedUnitIsQueuedAgain) {
  Scheduler s({2.0, 10.0, 4.0}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  s.on_failure(1, "a");
  EXPECT_EQ(s.queued(), 1);
  EXPECT_FALSE(s.generation_done());
}

}  // namespace
}  // namespace qdfleet

namespace qdfleet {
namespace {

TEST(Scheduler, UnitIsQuarantinedAfterMaxAttemptsOfFailure) {
  Scheduler s({2.0, 10.0, 4.0, 3}, kRun);
  s.enqueue(units(1, 2));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  for (int attempt = 1; attempt <= 3; ++attempt) {
    auto a = s.assign(0.0);
    ASSERT_EQ(a.size(), 1u);
    ASSERT_EQ(a[0].unit.unit_id, 1);
    s.on_failure(1, "a");
    s.on_credit("a", kRun, 1, a[0].worker_seq, 1, 0.0);
  }
  const auto q = s.take_quarantined();
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(q[0].unit_id, 1);
  EXPECT_EQ(s.quarantined(), 1u);
  EXPECT_TRUE(s.take_quarantined().empty());
  // The other unit is unaffected, and a late answer for the quarantined one is a duplicate.
  auto a = s.assign(0.0);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].unit.unit_id, 2);
  EXPECT_EQ(s.on_result(1, "a", 0.01, 0.1), Scheduler::Outcome::kDuplicate);
}

TEST(Scheduler, ExpiredLeasesOfLiveWorkersSpendNoAttempts) {
  Scheduler s({1.0, 10.0, 100.0, 1}, kRun);
  s.enqueue(units(1, 1));
  for (int round = 0; round < 5; ++round) {
    const double t = 2.0 * round;
    s.on_credit("a", kRun, 1, round, 1, t);  // got every earlier unit, one slot free
    ASSERT_EQ(s.assign(t).size(), 1u) << round;
    EXPECT_EQ(s.expire(t + 1.5), 1);
  }
  EXPECT_TRUE(s.take_quarantined().empty());
  EXPECT_EQ(s.reissued(), 5u);
}

TEST(Scheduler, DeathOfTheHolderAfterItsAcknowledgementSpendsAnAttempt) {
  Scheduler s({100.0, 10.0, 1.0, 1}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  s.on_credit("a", kRun, 0, 1, 1, 0.1);  // acknowledged seq 1
  s.expire(2.0);  // "a" silent for 1.9 s > 1 s
  EXPECT_EQ(s.take_quarantined().size(), 1u);
  EXPECT_TRUE(s.generation_done());
}

TEST(Scheduler, ARestartedWorkerIsLostAtOnceAndTheUnitsItHadAcknowledgedSpendAnAttempt) {
  Scheduler s({100.0, 10.0, 100.0, 1}, kRun);
  s.enqueue(units(1, 2));
  s.on_credit("a", 0, 2, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 2u);
  s.on_credit("a", kRun, 0, 1, 1, 0.1);  // acknowledged seq 1 (unit 1), not unit 2 yet
  EXPECT_EQ(s.on_restart("a"), 1);        // unit 2 back in the queue; unit 1 quarantined
  EXPECT_EQ(s.workers_lost(), 1u);
  const auto q = s.take_quarantined();
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(q[0].unit_id, 1);
  EXPECT_EQ(s.queued(), 1);
  EXPECT_EQ(s.on_restart("nobody"), 0);
  // The new process starts from scratch: its first unit is unit 2.
  s.on_credit("a", 0, 1, 0, 1, 0.2);
  const auto a = s.assign(0.2);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].unit.unit_id, 2);
}

TEST(Scheduler, TheFailureOfACopyWhoseLeaseRanOutSpendsAnAttemptOnce) {
  Scheduler s({1.0, 10.0, 100.0, 2}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  s.on_credit("a", kRun, 0, 1, 1, 0.5);
  EXPECT_EQ(s.expire(1.5), 1);  // a hung evaluation: the lease runs out, no attempt spent
  s.on_failure(1, "b");         // no copy of "b" ever: nothing
  s.on_failure(1, "a");         // "a" gives up on it: one attempt
  s.on_failure(1, "a");         // the same report again: nothing
  EXPECT_TRUE(s.take_quarantined().empty());
  s.on_credit("b", 0, 1, 0, 1, 1.6);
  ASSERT_EQ(s.assign(1.6).size(), 1u);
  s.on_failure(1, "b");         // the second attempt: quarantined
  EXPECT_EQ(s.take_quarantined().size(), 1u);
}

TEST(Scheduler, AWorkerWithoutTheRunsTaskGetsNoUnitAndCountsNoThreads) {
  Scheduler s({100.0, 10.0, 100.0, 3}, kRun);
  s.enqueue(units(1, 2));
  s.on_credit("a", 0, 4, 0, 4, 0.0);
  s.on_credit("b", 0, 4, 0, 2, 0.0);
  s.set_serves_task("a", false);
  EXPECT_EQ(s.workers_without_task(), 1);
  EXPECT_EQ(s.total_threads(), 2);
  EXPECT_EQ(s.workers_alive(), 2);
  ASSERT_EQ(s.live_workers().size(), 1u);
  const auto given = s.assign(0.0);
  EXPECT_EQ(given.size(), 2u);
  for (const auto& a : given) EXPECT_EQ(a.worker_id, "b");
  s.set_serves_task("a", true);
  EXPECT_EQ(s.workers_without_task(), 0);
  EXPECT_EQ(s.total_threads(), 6);
}

TEST(Scheduler, DeathOfAWorkerThatNeverAcknowledgedSpendsNoAttempt) {
  Scheduler s({100.0, 10.0, 1.0, 1}, kRun);
  s.enqueue(units(1, 1));
  s.on_credit("impostor", 0, 1, 0, 1, 0.0);  // takes work, never confirms it
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  s.expire(2.0);
  EXPECT_TRUE(s.take_quarantined().empty());
  EXPECT_EQ(s.queued(), 1);
}

}  // namespace
}  // namespace qdfleet

namespace qdfleet {
namespace {

TEST(Scheduler, CreditLostWithItsMessagesIsRecoveredWhenTheLeaseExpires) {
  Scheduler s({1.0, 10.0, 100.0, 3}, kRun);
  s.enqueue(units(1, 2));
  s.on_credit("a", 0, 2, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 2u);  // both messages lost: the worker never sees them
  s.on_credit("a", 0, 2, 0, 1, 0.5);    // idle, reports no unit received
  EXPECT_TRUE(s.assign(0.5).empty());   // both still look in transit
  EXPECT_EQ(s.expire(1.5), 2);
  s.on_credit("a", 0, 2, 0, 1, 1.5);
  EXPECT_EQ(s.assign(1.5).size(), 2u);  // not starved
}

TEST(Scheduler, AResultProvesItsUnitWasReceived) {
  Scheduler s({100.0, 10.0, 100.0, 3}, kRun);
  s.enqueue(units(1, 3));
  s.on_credit("a", 0, 2, 0, 1, 0.0);
  ASSERT_EQ(s.assign(0.0).size(), 2u);
  // The worker's reports come from another run (e.g. after a hostile unit) and are ignored,
  // but its results still free its credit.
  s.on_credit("a", 999, 2, 1, 1, 0.1);
  EXPECT_EQ(s.on_result(1, "a", 0.01, 0.1), Scheduler::Outcome::kAccepted);
  EXPECT_EQ(s.on_result(2, "a", 0.01, 0.1), Scheduler::Outcome::kAccepted);
  EXPECT_EQ(s.assign(0.1).size(), 1u);
}

}  // namespace
}  // namespace qdfleet

namespace qdfleet {
namespace {

// `n` units queued for two workers, "a" and "b", one slot each.
Scheduler two_workers(SchedulerOptions options, int n) {
  Scheduler s(options, kRun);
  s.enqueue(units(1, n));
  s.on_credit("a", 0, 1, 0, 1, 0.0);
  s.on_credit("b", 0, 1, 0, 1, 0.0);
  return s;
}

// Two workers with one slot each; units 1 and 2 answered in 0.1 s measure the round trip
// (so the backup delay is max(0.002, 2 x 0.1) = 0.2 s), then unit 3 goes to one of them.
Scheduler with_one_unit_out(double lease_floor_s = 100.0) {
  Scheduler s = two_workers({lease_floor_s, 10.0, 100.0}, 3);
  const auto first = s.assign(0.0);
  EXPECT_EQ(first.size(), 2u);
  for (const Assignment& x : first) {
    EXPECT_EQ(s.on_result(x.unit.unit_id, x.worker_id, 0.05, 0.1), Scheduler::Outcome::kAccepted);
    s.on_credit(x.worker_id, kRun, 1, x.worker_seq, 1, 0.1);
  }
  EXPECT_DOUBLE_EQ(s.backup_delay(), 0.2);
  const auto third = s.assign(0.1);
  EXPECT_EQ(third.size(), 1u);
  EXPECT_EQ(third.at(0).unit.unit_id, 3);
  return s;
}

TEST(Scheduler, ALateUnitIsBackedUpOnceNothingIsQueued) {
  Scheduler s = with_one_unit_out();
  EXPECT_DOUBLE_EQ(s.next_backup_due(), 0.3);
  EXPECT_TRUE(s.assign(0.25).empty());  // out 0.15 s < 0.2 s
  // Its copy is presumed lost: fresh copies to both workers, the holder's credit freed.
  const auto backup = s.assign(0.31);
  ASSERT_EQ(backup.size(), 2u);
  EXPECT_EQ(backup[0].unit.unit_id, 3);
  EXPECT_EQ(backup[1].unit.unit_id, 3);
  EXPECT_NE(backup[0].worker_id, backup[1].worker_id);
  EXPECT_EQ(s.backups(), 2u);
  EXPECT_EQ(s.in_flight(), 1);
  EXPECT_TRUE(s.assign(0.32).empty());  // the copies are fresh
  // The first answer wins, whichever copy it comes from; the others are duplicates.
  EXPECT_EQ(s.on_result(3, backup[1].worker_id, 0.05, 0.4), Scheduler::Outcome::kAccepted);
  EXPECT_TRUE(s.generation_done());
  EXPECT_EQ(s.on_result(3, backup[0].worker_id, 0.05, 0.5), Scheduler::Outcome::kDuplicate);
  EXPECT_EQ(s.reissued(), 0u);  // no lease ran out
  EXPECT_EQ(s.next_backup_due(), HUGE_VAL);
}

TEST(Scheduler, ALateCopysAnswerIsStillTaken) {
  Scheduler s = with_one_unit_out();
  ASSERT_EQ(s.assign(0.31).size(), 2u);
  // The presumed-lost first copy was only slow: its answer wins all the same.
  s.on_credit("a", kRun, 0, 3, 1, 0.32);
  EXPECT_EQ(s.on_result(3, "a", 0.05, 0.33), Scheduler::Outcome::kAccepted);
  EXPECT_TRUE(s.generation_done());
}

TEST(Scheduler, ALateAnswersRoundTripCountsFromItsOwnCopy) {
  SchedulerOptions o{100.0, 10.0, 100.0};
  o.backup_copies = 1;
  Scheduler s = two_workers(o, 3);
  for (const Assignment& x : s.assign(0.0)) {  // two 0.1 s round trips: backup delay 0.2 s
    s.on_result(x.unit.unit_id, x.worker_id, 0.05, 0.1);
    s.on_credit(x.worker_id, kRun, 1, x.worker_seq, 1, 0.1);
  }
  const auto third = s.assign(0.1);
  ASSERT_EQ(third.size(), 1u);
  const std::string holder = third[0].worker_id;
  const auto backup = s.assign(0.31);
  ASSERT_EQ(backup.size(), 1u);
  ASSERT_NE(backup[0].worker_id, holder);
  // The first copy was slow, not lost: its 0.8 s round trip counts, so the delay follows the
  // slower fleet: twice the 90th percentile of {0.1, 0.1, 0.8} s.
  EXPECT_EQ(s.on_result(3, holder, 0.05, 0.9), Scheduler::Outcome::kAccepted);
  EXPECT_DOUBLE_EQ(s.backup_delay(), 1.6);
}

TEST(Scheduler, AWorkerSentSeveralCopiesCountsFromItsNewest) {
  Scheduler s = with_one_unit_out();
  ASSERT_EQ(s.assign(0.31).size(), 2u);  // backups to both workers, the first holder included
  // Either worker may be answering its backup copy (the first may have been lost): counting
  // from 0.1 s would add the backup delay to the round trip. 0.59 s from 0.31 s.
  EXPECT_EQ(s.on_result(3, "a", 0.05, 0.9), Scheduler::Outcome::kAccepted);
  EXPECT_DOUBLE_EQ(s.backup_delay(), 2 * 0.59);
}

TEST(Scheduler, NoBackupBeforeARoundTripIsMeasured) {
  Scheduler s = two_workers({1.0, 10.0, 100.0}, 1);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  EXPECT_DOUBLE_EQ(s.backup_delay(), 1.0);  // the lease
  EXPECT_TRUE(s.assign(0.9).empty());
  EXPECT_EQ(s.assign(1.0).size(), 2u);
}

TEST(Scheduler, BackupsRepeatWhileEveryCopyIsLostAndNeverStarveTheWorkers) {
  Scheduler s = with_one_unit_out();
  // Every copy is lost; the workers report their slot free and nothing received (they
  // never saw them): without the write-off each would look full after its first copy.
  // Five rounds at the backup delay, then each waits twice as long: 0.4 s, 0.8 s, ...
  double t = 0.1;
  for (int round = 0; round < 7; ++round) {
    const double wait = 0.2 * (1 << std::max(0, round - 4));
    EXPECT_NEAR(s.next_backup_due(), t + wait, 1e-9) << round;
    EXPECT_TRUE(s.assign(t + 0.99 * wait).empty()) << round;
    t += wait + 0.01;
    s.on_credit("a", kRun, 1, 0, 1, t);
    s.on_credit("b", kRun, 1, 0, 1, t);
    ASSERT_EQ(s.assign(t).size(), 2u) << round;
  }
  EXPECT_EQ(s.backups(), 14u);
  EXPECT_EQ(s.in_flight(), 1);
  EXPECT_EQ(s.on_result(3, "a", 0.05, t + 0.05), Scheduler::Outcome::kAccepted);
  EXPECT_TRUE(s.generation_done());
}

TEST(Scheduler, ABackupRoundNeverWaitsLongerThanTheLease) {
  Scheduler s = with_one_unit_out(1.0);
  double t = 0.1;
  for (double wait : {0.2, 0.2, 0.2, 0.2, 0.2, 0.4, 0.8, 1.0, 1.0}) {
    EXPECT_NEAR(s.next_backup_due(), t + wait, 1e-9) << wait;
    t += wait + 1e-6;
    s.on_credit("a", kRun, 1, 0, 1, t);
    s.on_credit("b", kRun, 1, 0, 1, t);
    ASSERT_EQ(s.assign(t).size(), 2u) << wait;
  }
}

TEST(Scheduler, ALateUnitWithNoCreditAnywhereWaitsAtTheHeadOfTheQueue) {
  Scheduler s = with_one_unit_out();
  s.on_credit("a", kRun, 0, 0, 1, 0.2);  // both full (of other runs' work, say)
  s.on_credit("b", kRun, 0, 0, 1, 0.2);
  EXPECT_TRUE(s.assign(0.31).empty());
  EXPECT_EQ(s.queued(), 1);
  s.on_credit("b", kRun, 1, 0, 1, 0.4);
  const auto a = s.assign(0.4);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].worker_id, "b");
  EXPECT_EQ(a[0].unit.unit_id, 3);
}

TEST(Scheduler, AFailedCopySpendsAnAttemptWhileAnotherIsStillOut) {
  Scheduler s = two_workers({100.0, 10.0, 100.0, 2}, 1);
  ASSERT_EQ(s.assign(0.0).size(), 1u);
  const auto backup = s.assign(100.5);  // no round trip yet: the lease is the delay
  ASSERT_EQ(backup.size(), 2u);
  s.on_failure(1, backup[0].worker_id);
  EXPECT_EQ(s.queued(), 0);  // the other copy may still answer
  EXPECT_EQ(s.in_flight(), 1);
  s.on_failure(1, backup[1].worker_id);  // the second failure of 2 allowed
  EXPECT_EQ(s.take_quarantined().size(), 1u);
  EXPECT_TRUE(s.generation_done());
}

TEST(Scheduler, ADeadHoldersCopyIsDroppedWhileAnotherIsStillOut) {
  Scheduler s = two_workers({100.0, 10.0, 1.0}, 2);
  const auto first = s.assign(0.0);
  ASSERT_EQ(first.size(), 2u);
  // "b" answers its unit in 0.1 s; "a" never answers (its copy of the other is lost).
  const Assignment& to_b = first[0].worker_id == "b" ? first[0] : first[1];
  const Assignment& to_a = first[0].worker_id == "a" ? first[0] : first[1];
  EXPECT_EQ(s.on_result(to_b.unit.unit_id, "b", 0.05, 0.1), Scheduler::Outcome::kAccepted);
  s.on_credit("b", kRun, 1, to_b.worker_seq, 1, 0.1);
  const auto backup = s.assign(0.35);
  ASSERT_EQ(backup.size(), 2u);
  for (const Assignment& x : backup) EXPECT_EQ(x.unit.unit_id, to_a.unit.unit_id);
  s.on_credit("b", kRun, 0, backup[0].worker_id == "b" ? backup[0].worker_seq : backup[1].worker_seq, 1, 0.9);
  EXPECT_EQ(s.expire(1.2), 0);  // "a" forgotten; "b" still holds a copy: nothing re-queued
  EXPECT_EQ(s.workers_alive(), 1);
  EXPECT_EQ(s.in_flight(), 1);
  EXPECT_EQ(s.on_result(to_a.unit.unit_id, "b", 0.05, 1.3), Scheduler::Outcome::kAccepted);
  EXPECT_TRUE(s.generation_done());
}

}  // namespace
}  // namespace qdfleet
