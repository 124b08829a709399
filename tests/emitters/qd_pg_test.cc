// QD-PG: the task it needs, its three kinds of offspring, the two learners and the state
// archive it feeds, the novelty rewards of the diversity critic, determinism whatever the
// thread count, its checkpoint state, and the fleet's trajectories matching local ones.
// ctest: THREADS qdfleet_run qdfleet_worker
#include "master/emitters/qd_pg.h"

#include <gtest/gtest.h>

#include "tests/emitters/emitter_fixture.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

using namespace fixture;

// The fixture's ant_uni experiment (12-step episodes, 8-8 policies) with kQdPg and `extra`.
Experiment make_qd_pg(const std::string& extra = "", uint64_t evals = 50) {
  return make(with_settings(kQdPg, extra), 10, evals);
}

QdPgEmitter& qd_pg(Experiment& e) { return dynamic_cast<QdPgEmitter&>(*e.emitter); }

TEST(QdPg, RefusesTasksThatAreNotMarkovDecisionProcesses) { expect_refuses_tasks_that_are_not_mdps("qd_pg"); }

TEST(QdPg, RejectsBadSettings) {
  expect_bad_settings_refused(
      "qd_pg", {"quality_pg_batch_size: 0 diversity_pg_batch_size: 0 ga_batch_size: 0", "iso_sigma: -1",
                "archive_max_size: 0", "num_nearest_neighb: 0", "novelty_scaling_ratio: 0",
                "archive_acceptance_threshold: -0.5", "learner { soft_tau_update: 1 }",
                "learner { policy_delay: 0 }", "learner { replay_buffer_size: 0 }",
                "learner { pg_learning_rate: 2 }"});
}

TEST(QdPg, OffspringAreQualityThenDiversityGradientsThenIsolineChildren) {
  Experiment e = make_qd_pg();
  QdPgEmitter& q = qd_pg(e);
  EXPECT_NE(capability<LearnsFromTrajectories>(q), nullptr);
  EXPECT_EQ(q.batch_size(), 10);
  run_generations(e, 1);
  ASSERT_GT(q.buffer().size(), 0);
  ASSERT_GT(q.state_archive().size(), 0);
  EXPECT_EQ(q.quality().steps(), 6);
  EXPECT_EQ(q.diversity().steps(), 6);
  // The two learners learn from different rewards: they differ after the same steps.
  EXPECT_NE(q.quality().critic1(), q.diversity().critic1());
  const CandidateBatch c = q.ask(1, *e.archive);
  ASSERT_EQ(c.size(), 10);
  const Eigen::MatrixXf x = c.genotypes();
  EXPECT_EQ(Eigen::VectorXf(x.col(3)), q.quality().greedy_policy());
  EXPECT_EQ(Eigen::VectorXf(x.col(6)), q.diversity().greedy_policy());
  // Gradient children (0-2 and 4-5) are elites after 4 Adam steps of learning rate 1e-3;
  // isoline children (7-9) of iso_sigma 0.005 and line_sigma 0.05 move farther.
  for (int j : {0, 1, 2, 4, 5}) {
    float nearest = std::numeric_limits<float>::infinity();
    for (int cell : e.archive->selection_order())
      nearest = std::min(nearest, (e.archive->genotypes().col(cell) - x.col(j)).cwiseAbs().maxCoeff());
    EXPECT_GT(nearest, 0.0f) << j;
    EXPECT_LT(nearest, 4 * 1e-3f * 1.01f) << j;
  }
}

TEST(QdPg, StatesOfEveryValidTransitionEnterTheStateArchive) {
  // ant_uni's state descriptors are the feet contacts, 0 or 1 each: at most 16 distinct ones,
  // all farther than the threshold 0.1 from each other, so the archive holds exactly the
  // distinct contact patterns of the transitions' states.
  Experiment e = make_qd_pg();
  QdPgEmitter& q = qd_pg(e);
  const CandidateBatch c = q.ask(0, *e.archive);
  const Evaluations ev = evaluate(e, c, 0);
  q.tell(0, c, ev, *e.archive);
  std::set<std::vector<float>> patterns;
  int64_t transitions = 0;
  for (int i = 0; i < ev.size(); ++i) {
    if (!ev.valid[i]) continue;
    const Trajectory& t = ev.trajectories[i];
    transitions += t.steps();
    for (int s = 0; s < t.steps(); ++s) patterns.insert({t.states.col(s).data(), t.states.col(s).data() + 4});
  }
  EXPECT_EQ(q.buffer().size(), transitions);
  EXPECT_EQ(q.state_archive().size(), static_cast<int64_t>(patterns.size()));
  for (int64_t j = 0; j < q.state_archive().size(); ++j) {
    const Eigen::VectorXf p = q.state_archive().data().col(j);
    EXPECT_EQ(patterns.count({p.data(), p.data() + 4}), 1u);
  }
}

TEST(QdPg, TheDiversityLearnerAloneLearnsFromNoveltyRewards) {
  // Scaling the novelty reward changes what the diversity learner learns and nothing else.
  Experiment base = make_qd_pg(), scaled = make_qd_pg("novelty_scaling_ratio: 3");
  run_generations(base, 1);
  run_generations(scaled, 1);
  EXPECT_EQ(qd_pg(base).quality().digest(), qd_pg(scaled).quality().digest());
  EXPECT_NE(qd_pg(base).diversity().digest(), qd_pg(scaled).diversity().digest());
  expect_same_archive(base.to_checkpoint().archive(), scaled.to_checkpoint().archive());
  const Eigen::VectorXf novelty = qd_pg(base).state_archive().novelty(qd_pg(base).buffer().sample(64, 3).states);
  EXPECT_TRUE(novelty.allFinite());
  EXPECT_GE(novelty.minCoeff(), 0.0f);
}

TEST(QdPg, ArchiveAndLearnersDoNotDependOnTheThreadCount) {
  Experiment one = make_qd_pg("threads: 1"), three = make_qd_pg("threads: 3");
  run_generations(one, 3);
  run_generations(three, 3);
  expect_same_archive(one.to_checkpoint().archive(), three.to_checkpoint().archive());
  EXPECT_EQ(one.emitter->save_state(), three.emitter->save_state());
}

TEST(QdPg, StateRoundTripsAndTheRunContinuesExactly) {
  Experiment a = make_qd_pg();
  run_generations(a, 2);
  Experiment b = Experiment::resume(a.to_checkpoint(), config::ExperimentConfig());
  run_generations(a, 1);
  run_generations(b, 1);
  expect_same_archive(a.to_checkpoint().archive(), b.to_checkpoint().archive());
  EXPECT_EQ(a.emitter->save_state(), b.emitter->save_state());
  // Another state-archive size (all else equal) refuses the state.
  std::string smaller = kQdPg;
  smaller.replace(smaller.find("archive_max_size: 50"), 20, "archive_max_size: 40");
  Experiment other = make(smaller);
  EXPECT_THROW(other.emitter->load_state(a.emitter->save_state()), ConfigError);
  EXPECT_THROW(other.emitter->load_state("not a state"), ConfigError);
}

TEST(QdPg, TheFleetDeliversTheTrajectoriesALocalRunSees) {
  Experiment local = make_qd_pg("", 40), fleet = make_qd_pg("", 40);
  run_generations(local, 4);
  const InProcessRun r = run_in_process(fleet, 2, false);
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(fleet.evaluations, 40u);
  expect_same_archive(local.to_checkpoint().archive(), fleet.to_checkpoint().archive());
  EXPECT_EQ(local.emitter->save_state(), fleet.emitter->save_state());
  EXPECT_TRUE(r.summary.rejected.empty());
}

TEST(QdPg, ChildrenComputedElsewhereInAnyOrderGiveTheSameRun) { expect_deferred_children_are_the_same(kQdPg); }

TEST(QdPg, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("qd_pg", kQdPg);
}

}  // namespace
}  // namespace qdfleet
