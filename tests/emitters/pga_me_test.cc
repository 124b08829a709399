// PGA-ME: the task it needs, its offspring, the learner it feeds, determinism whatever the
// thread count, its checkpoint state, and the fleet's trajectories matching local ones.
// ctest: THREADS qdfleet_run qdfleet_worker
#include "master/emitters/pga_me.h"

#include <google/protobuf/unknown_field_set.h>
#include <gtest/gtest.h>

#include "tests/emitters/emitter_fixture.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

using namespace fixture;

// The fixture's ant_uni experiment (12-step episodes, 8-8 policies) with kPgaMe and `extra`.
Experiment make_pga(const std::string& extra = "", uint64_t evals = 60) {
  return make(with_settings(kPgaMe, extra), 10, evals);
}

TEST(PgaMe, RefusesTasksThatAreNotMarkovDecisionProcesses) { expect_refuses_tasks_that_are_not_mdps("pga_me"); }

TEST(PgaMe, RejectsBadSettings) {
  expect_bad_settings_refused("pga_me", {"batch_size: 1", "proportion_pg: 1.5", "learner { soft_tau_update: 0 }",
                                         "learner { discount: 1.2 }", "learner { policy_delay: 0 }",
                                         "learner { replay_buffer_size: 0 }", "learner { critic_hidden: [0] }",
                                         "learner { pg_learning_rate: -1 }"});
}

TEST(PgaMe, OffspringAreIsolineThenPolicyGradientThenTheGreedyActor) {
  Experiment e = make_pga();
  auto& pga = dynamic_cast<PgaMeEmitter&>(*e.emitter);
  EXPECT_NE(capability<LearnsFromTrajectories>(pga), nullptr);
  EXPECT_EQ(pga.isoline_children(), 5);
  EXPECT_EQ(pga.pg_children(), 4);
  run_generations(e, 1);
  ASSERT_GT(pga.buffer().size(), 0);
  EXPECT_EQ(pga.learner().steps(), 6);  // critic_training_steps after the first generation
  const CandidateBatch c = pga.ask(1, *e.archive);
  ASSERT_EQ(c.size(), 10);
  const Eigen::MatrixXf x = c.genotypes();
  EXPECT_EQ(Eigen::VectorXf(x.col(9)), pga.learner().greedy_policy());
  // Policy-gradient children are their parents after a few Adam steps: close to an elite,
  // and not an elite itself.
  for (int j = 5; j < 9; ++j) {
    float nearest = std::numeric_limits<float>::infinity();
    for (int cell : e.archive->selection_order())
      nearest = std::min(nearest, (e.archive->genotypes().col(cell) - x.col(j)).cwiseAbs().maxCoeff());
    EXPECT_GT(nearest, 0.0f);
    EXPECT_LT(nearest, 4 * 1e-3f * 1.01f);  // 4 steps of Adam move a parameter by at most 4 lr
  }
}

TEST(PgaMe, TransitionsEnterTheBufferInCandidateOrder) {
  Experiment e = make_pga();
  auto& pga = dynamic_cast<PgaMeEmitter&>(*e.emitter);
  const CandidateBatch c = pga.ask(0, *e.archive);
  const Evaluations ev = evaluate(e, c, 0);
  pga.tell(0, c, ev, *e.archive);
  int64_t at = 0;
  for (int i = 0; i < ev.size(); ++i) {
    if (!ev.valid[i]) continue;
    const Trajectory& t = ev.trajectories[i];
    ASSERT_GT(t.steps(), 0);
    const TransitionBatch first = pga.buffer().at(at);
    EXPECT_EQ(Eigen::VectorXf(first.obs.col(0)), Eigen::VectorXf(t.obs.col(0)));
    EXPECT_EQ(Eigen::VectorXf(first.next_obs.col(0)), Eigen::VectorXf(t.obs.col(1)));
    EXPECT_EQ(first.rewards[0], t.rewards[0]);
    at += t.steps();
  }
  EXPECT_EQ(pga.buffer().size(), at);
}

TEST(PgaMe, ArchiveAndLearnerDoNotDependOnTheThreadCount) {
  Experiment one = make_pga("threads: 1"), three = make_pga("threads: 3");
  run_generations(one, 3);
  run_generations(three, 3);
  expect_same_archive(one.to_checkpoint().archive(), three.to_checkpoint().archive());
  EXPECT_EQ(dynamic_cast<PgaMeEmitter&>(*one.emitter).learner().digest(),
            dynamic_cast<PgaMeEmitter&>(*three.emitter).learner().digest());
}

TEST(PgaMe, StateRoundTripsAndTheRunContinuesExactly) {
  Experiment a = make_pga();
  run_generations(a, 2);
  // Through a checkpoint, as a resumed run.
  Experiment b = Experiment::resume(a.to_checkpoint(), config::ExperimentConfig());
  run_generations(a, 1);
  run_generations(b, 1);
  expect_same_archive(a.to_checkpoint().archive(), b.to_checkpoint().archive());
  EXPECT_EQ(a.emitter->save_state(), b.emitter->save_state());
  // Another network shape refuses the state.
  std::string other_shape = kPgaMe;
  other_shape.replace(other_shape.find("critic_hidden: [16, 16]"), 23, "critic_hidden: [8, 8]");
  Experiment other = make(other_shape, 10, 60);
  EXPECT_THROW(other.emitter->load_state(a.emitter->save_state()), ConfigError);
  EXPECT_THROW(other.emitter->load_state("not a state"), ConfigError);
}

TEST(PgaMe, TheFleetDeliversTheTrajectoriesALocalRunSees) {
  // Master and worker over the in-process bus: results and trajectory chunks on the wire,
  // put together by the master, give the local loop's archive and learner.
  Experiment local = make_pga("", 40), fleet = make_pga("", 40);
  run_generations(local, 4);
  const InProcessRun r = run_in_process(fleet, 2, false);
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(fleet.evaluations, 40u);
  expect_same_archive(local.to_checkpoint().archive(), fleet.to_checkpoint().archive());
  EXPECT_EQ(dynamic_cast<PgaMeEmitter&>(*local.emitter).learner().digest(),
            dynamic_cast<PgaMeEmitter&>(*fleet.emitter).learner().digest());
  EXPECT_GT(r.summary.result_bytes_per_eval, 12 * 4 * (27 + 8 + 1));  // the trajectories travelled
  EXPECT_TRUE(r.summary.rejected.empty());
}

TEST(PgaMe, ChildrenComputedElsewhereInAnyOrderGiveTheSameRun) { expect_deferred_children_are_the_same(kPgaMe); }

TEST(PgaMe, TheLearnersSettingsAsAnEarlierVersionKeptThemAreRefusedNotIgnored) {
  // Such a version's checkpoint holds them as fields this one reserves (pga_me.proto).
  config::ExperimentConfig c = parse_config_text(config_text(kPgaMe), "test");
  config::PgaMe& pga = *c.mutable_emitter()->mutable_pga_me();
  pga.GetReflection()->MutableUnknownFields(&pga)->AddVarint(6, 300);  // critic_training_steps: 300
  try {
    Experiment::create(c);
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("emitter.pga_me holds the learner's settings as an earlier version"),
              std::string::npos) << e.what();
  }
}

TEST(PgaMe, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("pga_me", kPgaMe);
}

}  // namespace
}  // namespace qdfleet
