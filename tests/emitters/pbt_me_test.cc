// PBT-ME and PBT: the phases of an iteration (what each generation asks for and what its
// evaluations feed), agent genes behind every elite, determinism whatever the thread count,
// exact resumption, the TD3 variant, PBT's passive archive, and the settings refused.
// ctest: THREADS qdfleet_run qdfleet_worker
#include "master/emitters/pbt_me.h"

#include <gtest/gtest.h>

#include "common/learning/training_work.h"
#include "master/run/checkpoint.h"
#include "tests/emitters/emitter_fixture.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

using namespace fixture;

// halfcheetah_uni, 10-step episodes, 8-8 policies, a 3 x 3 grid; 10 agents of 16-16 critics,
// 2 exploring episodes and 20 training steps an iteration.
std::string pbt_config(const std::string& emitter, bool sac = true) {
  return std::string("name: \"pbt\" seed: 3 task { name: \"halfcheetah_uni\" robot { episode_length: 10 "
                     "hidden_sizes: [8, 8] policy_head: ") +
         (sac ? "TANH_GAUSSIAN" : "DETERMINISTIC") + " } } archive { grid { shape: [3, 3] } } emitter { " + emitter +
         " } budget { max_evaluations: 100000 } output { checkpoint_every: 0 }";
}
const char* const kAgents =
    "agents { population: 10 training_steps: 20 exploration_episodes: 2 transitions_batch_size: 16 "
    "critic_hidden: [16, 16] threads: 2 }";

std::string pbt_me(const std::string& extra = "", const std::string& agents = kAgents) {
  return "pbt_me { " + agents + " offspring: 6 worst_fraction: 0.2 best_fraction: 0.2 archive_fraction: 0.4 " + extra +
         " }";
}

Experiment make_pbt(const std::string& emitter, bool sac = true) {
  return Experiment::create(parse_config_text(pbt_config(emitter, sac), "test"));
}

PopulationEmitter& population(Experiment& e) { return dynamic_cast<PopulationEmitter&>(*e.emitter); }

std::vector<std::string> agent_digests(Experiment& e) {
  std::vector<std::string> d;
  for (const Agent& a : population(e).agents()) d.push_back(a.digest());
  return d;
}

TEST(PbtMe, AnIterationExploresAndTrainsThenEvaluatesTheAgentsAndIsolineChildren) {
  Experiment e = make_pbt(pbt_me());
  PopulationEmitter& p = population(e);
  ASSERT_EQ(p.agents().size(), 10u);
  // Identically initialised agents (PBT-ME Sec. 4), different hyperparameters.
  EXPECT_EQ(p.agents()[0].policy(), p.agents()[9].policy());
  EXPECT_NE(p.agents()[0].hyperparameters().values(), p.agents()[9].hyperparameters().values());
  // Generation 0: the 10 agents and 6 random agents, evaluated as they are.
  CandidateBatch init = e.emitter->ask(0, *e.archive);
  ASSERT_EQ(init.size(), 16);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(init.exploration_of(i), 0.0f);
  EXPECT_TRUE(init.trajectories_wanted());
  const Evaluations init_results = evaluate(e, init, 0);
  const uint64_t steps0 = e.emitter->counted_environment_steps(init, init_results);
  EXPECT_GT(steps0, 0u);
  e.emitter->tell(0, init, init_results, *e.archive);
  ASSERT_GT(e.archive->filled(), 0);
  for (int cell : e.archive->filled_cells()) EXPECT_NE(p.elite_genes(cell), nullptr) << cell;
  for (const Agent& a : p.agents()) EXPECT_GT(a.buffer().size(), 0);  // the first evaluations
  const int filled0 = e.archive->filled();
  // Generation 1: two exploring episodes an agent (SAC explores with its own scale, 1), which
  // enter the agents' buffers only; then the agents train.
  const std::vector<std::string> before = agent_digests(e);
  CandidateBatch explore = e.emitter->ask(1, *e.archive);
  ASSERT_EQ(explore.size(), 20);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(explore.exploration_of(i), 1.0f);
    EXPECT_EQ(explore.genotype(i), p.agents()[i / 2].policy());
  }
  EXPECT_EQ(e.emitter->counted_evaluations(explore), 20);
  EXPECT_TRUE(explore.trajectories_wanted());
  const std::vector<int64_t> sizes = [&] {
    std::vector<int64_t> s;
    for (const Agent& a : p.agents()) s.push_back(a.buffer().size());
    return s;
  }();
  const Evaluations explored = evaluate(e, explore, 1);
  // Every exploring episode's steps count: 20 episodes of 10 steps (halfcheetah never ends early).
  const uint64_t explore_steps = e.emitter->counted_environment_steps(explore, explored);
  EXPECT_EQ(explore_steps, 20u * 10);
  const InsertStats none = e.emitter->tell(1, explore, explored, *e.archive);
  EXPECT_EQ(none.offered, 0);
  EXPECT_EQ(e.archive->filled(), filled0);
  const std::vector<std::string> after = agent_digests(e);
  for (size_t i = 0; i < after.size(); ++i) {
    EXPECT_GT(p.agents()[i].buffer().size(), sizes[i]) << i;
    EXPECT_NE(after[i], before[i]) << "agent " << i << " trained";
  }
  // Generation 2: the trained agents, then 6 isoline children, evaluated deterministically.
  CandidateBatch evaluate_batch = e.emitter->ask(2, *e.archive);
  ASSERT_EQ(evaluate_batch.size(), 16);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(evaluate_batch.genotype(i), p.agents()[i].policy());
  for (int i = 0; i < 16; ++i) EXPECT_EQ(evaluate_batch.exploration_of(i), 0.0f);
  EXPECT_FALSE(evaluate_batch.trajectories_wanted());  // evaluations fill no buffer
  const Evaluations evaluated = evaluate(e, evaluate_batch, 2);
  EXPECT_GT(e.emitter->counted_environment_steps(evaluate_batch, evaluated), 0u);
  e.emitter->tell(2, evaluate_batch, evaluated, *e.archive);
  EXPECT_EQ(p.iterations(), 1u);
  for (int cell : e.archive->filled_cells()) EXPECT_NE(p.elite_genes(cell), nullptr) << cell;
}

TEST(PbtMe, ArchiveAndAgentsDoNotDependOnTheThreadCount) {
  Experiment one = make_pbt(pbt_me("", std::string(kAgents).replace(std::string(kAgents).find("threads: 2"), 10, "threads: 1")));
  Experiment three = make_pbt(pbt_me("", std::string(kAgents).replace(std::string(kAgents).find("threads: 2"), 10, "threads: 3")));
  run_generations(one, 5);
  run_generations(three, 5);
  expect_same_archive(one.to_checkpoint().archive(), three.to_checkpoint().archive());
  EXPECT_EQ(agent_digests(one), agent_digests(three));
}

TEST(PbtMe, StateRoundTripsAndTheRunContinuesExactly) {
  for (int generations : {1, 2, 3}) {  // resumed before an explore and before an evaluate generation
    Experiment a = make_pbt(pbt_me());
    run_generations(a, generations);
    // Through the file's bytes: the buffers travel as the checkpoint's attachments.
    Experiment b = Experiment::resume(parse_checkpoint(checkpoint_bytes(a.to_checkpoint()), "cp"),
                                      config::ExperimentConfig());
    EXPECT_EQ(agent_digests(a), agent_digests(b)) << generations;
    run_generations(a, 2);
    run_generations(b, 2);
    expect_same_archive(a.to_checkpoint().archive(), b.to_checkpoint().archive());
    EXPECT_EQ(a.emitter->save_state(), b.emitter->save_state()) << generations;
    EXPECT_EQ(agent_digests(a), agent_digests(b)) << generations;
  }
  Experiment other = make_pbt(pbt_me("", "agents { population: 10 critic_hidden: [8, 8] }"));
  Experiment a = make_pbt(pbt_me());
  run_generations(a, 1);
  EXPECT_THROW(other.emitter->load_state(a.emitter->save_state()), ConfigError);
  EXPECT_THROW(other.emitter->load_state("not a state"), ConfigError);
}

TEST(PbtMe, TheFleetGivesTheLocalLoopsArchiveAndAgents) {
  // Master and worker over the in-process bus: exploring units with their scales, the
  // trajectories back, the agents trained between generations.
  const std::string config = pbt_config(pbt_me());
  auto make_budget = [&](uint64_t evals) {
    config::ExperimentConfig c = parse_config_text(config, "test");
    c.mutable_budget()->set_max_evaluations(evals);
    return Experiment::create(c);
  };
  Experiment local = make_budget(88), fleet = make_budget(88);  // init, two iterations: 16 + 2 x (20 + 16)
  run_generations(local, 5);
  const InProcessRun r = run_in_process(fleet, 2, false);
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(fleet.evaluations, 88u);
  expect_same_archive(local.to_checkpoint().archive(), fleet.to_checkpoint().archive());
  EXPECT_EQ(agent_digests(local), agent_digests(fleet));
  EXPECT_EQ(local.emitter->save_state(), fleet.emitter->save_state());
  EXPECT_TRUE(r.summary.rejected.empty());
}

TEST(PbtMe, DeferredTrainingGivesTheSameAgentsWhoeverTrainsEachOne) {
  // As the master spreads the agents over the fleet (FleetTraining): some trained in place,
  // the others on copies whose learners are handed back, a second copy refused. And what a
  // worker's buffer rests on: an agent's buffer is the one its origin had at the last
  // training, plus the transitions added since.
  Experiment own = make_pbt(pbt_me()), deferred = make_pbt(pbt_me());
  DefersTraining* deferring = capability<DefersTraining>(*deferred.emitter);
  ASSERT_NE(deferring, nullptr);
  deferring->defer_training(true);
  std::vector<std::string> buffers_at_training;  // by agent
  int works = 0, copies_seen = 0;
  for (int g = 0; g < 9; ++g) {
    const CandidateBatch a = own.emitter->ask(own.generation, *own.archive);
    const CandidateBatch b = deferred.emitter->ask(deferred.generation, *deferred.archive);
    ASSERT_EQ(a.genotypes(), b.genotypes()) << "generation " << g;
    own.emitter->tell(own.generation, a, evaluate(own, a, own.generation), *own.archive);
    deferred.emitter->tell(deferred.generation, b, evaluate(deferred, b, deferred.generation), *deferred.archive);
    std::shared_ptr<TrainingWork> work = deferring->take_training_work();
    EXPECT_EQ(work != nullptr, g % 2 == 1) << "training after each exploring generation, generation " << g;
    if (work) {
      ++works;
      ASSERT_EQ(work->size(), 10);
      for (int i = 0; i < work->size(); ++i) {
        const int agent = work->job(i).agent;
        const int origin = work->buffer_origin(agent);
        copies_seen += origin != agent;
        if (buffers_at_training.empty()) continue;
        const ReplayBuffer& now = work->agent_of(i).buffer();
        ReplayBuffer rebuilt(now.capacity(), now.obs_dim(), now.action_dim(), now.state_dim());
        rebuilt.load(buffers_at_training[static_cast<size_t>(origin)]);
        ASSERT_EQ(rebuilt.added(), work->added_before(agent));
        rebuilt.append(now.save_since(work->added_before(agent)));
        EXPECT_EQ(rebuilt.save(), now.save()) << "agent " << agent << " from " << origin;
      }
      for (int i = work->size() - 1; i >= 0; --i) {
        if (i % 3 == 0) {
          work->train_in_place(i);
        } else {
          std::string learner = work->train_copy(i);
          ASSERT_FALSE(learner.empty());
          EXPECT_TRUE(work->set_learner(i, learner));
          EXPECT_FALSE(work->set_learner(i, "a second copy"));
          EXPECT_TRUE(work->train_copy(i).empty()) << "a copy of a job already done stops";
        }
      }
      ASSERT_TRUE(work->complete());
      work->apply();
      buffers_at_training.clear();
      for (const Agent& agent : population(deferred).agents()) buffers_at_training.push_back(agent.buffer().save());
    }
    own.generation += 1;
    deferred.generation += 1;
    EXPECT_EQ(agent_digests(own), agent_digests(deferred)) << "generation " << g;
  }
  EXPECT_EQ(works, 4);
  EXPECT_GT(copies_seen, 0) << "no agent became a copy: the origins went untested";
  expect_same_archive(own.to_checkpoint().archive(), deferred.to_checkpoint().archive());
  EXPECT_EQ(own.emitter->save_state(), deferred.emitter->save_state());
}

TEST(PbtMe, AgentsTrainedOnTheWorkersGiveTheLocalLoopsArchiveAndAgents) {
  // scheduler.agents_on_workers over the in-process bus: train units, learners and buffers
  // sent whole the first time and as new transitions after, learners back.
  config::ExperimentConfig c = parse_config_text(pbt_config(pbt_me()), "test");
  c.mutable_budget()->set_max_evaluations(160);  // init and four iterations
  Experiment local = Experiment::create(c);
  c.mutable_scheduler()->set_agents_on_workers(true);
  Experiment fleet = Experiment::create(c);
  run_local(local, 100);
  const InProcessRun r = run_in_process(fleet, 2, false);
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(fleet.evaluations, 160u);
  expect_same_archive(local.to_checkpoint().archive(), fleet.to_checkpoint().archive());
  EXPECT_EQ(agent_digests(local), agent_digests(fleet));
  EXPECT_EQ(local.emitter->save_state(), fleet.emitter->save_state());
  EXPECT_TRUE(r.summary.rejected.empty());
  const TrainingCounts& t = r.summary.training;
  EXPECT_EQ(t.by_workers + t.by_master, 4u * 10u);
  EXPECT_GT(t.by_workers, 0u);
  EXPECT_GE(t.units, t.by_workers);
  // After the first training a worker holds the buffers of the agents it trained: their
  // next units bring the transitions added since, not the whole buffer.
  EXPECT_EQ(t.buffers_whole + t.buffers_updated, t.units);
  EXPECT_GT(t.buffers_updated, 0u);
  EXPECT_LT(t.buffers_whole, t.units);
}

TEST(PbtMe, TheBuffersAreTheCheckpointsAttachmentsAndEarlierLayoutsStillResume) {
  // The paper's 80 agents hold 2-3.5 GB of buffers, more than a protobuf message may: each
  // agent's buffer is an attachment of the checkpoint, outside its message.
  Experiment a = make_pbt(pbt_me());
  run_generations(a, 2);
  const checkpoint::Checkpoint cp = a.to_checkpoint();
  ASSERT_EQ(cp.attachments_size(), 10);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(cp.attachments(i), population(a).agents()[i].buffer().save()) << i;
  config::PbtState state;
  ASSERT_TRUE(state.ParseFromString(cp.emitter_state()));
  for (const config::PbtAgentState& agent : state.agents()) EXPECT_FALSE(agent.has_replay_buffer());

  // Resumed without them, or with another count: refused; the state alone cannot run.
  checkpoint::Checkpoint without = cp;
  without.clear_attachments();
  try {
    Experiment::resume(without, config::ExperimentConfig());
    ADD_FAILURE() << "resumed without the buffers";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("0 attachments, expected 10"), std::string::npos) << error.what();
  }
  checkpoint::Checkpoint extra = cp;
  extra.add_attachments(cp.attachments(0));
  EXPECT_THROW(Experiment::resume(extra, config::ExperimentConfig()), ConfigError);
  checkpoint::Checkpoint damaged = cp;
  damaged.mutable_attachments(3)->resize(damaged.attachments(3).size() - 4);
  EXPECT_THROW(Experiment::resume(damaged, config::ExperimentConfig()), ConfigError);
  Experiment bare = make_pbt(pbt_me());
  bare.emitter->load_state(cp.emitter_state());
  EXPECT_THROW(bare.emitter->ask(2, *bare.archive), std::logic_error);

  // Checkpoints written before, with the buffers inside the state, resume the same.
  checkpoint::Checkpoint earlier = cp;
  for (int i = 0; i < 10; ++i) state.mutable_agents(i)->set_replay_buffer(cp.attachments(i));
  earlier.set_emitter_state(state.SerializeAsString());
  earlier.clear_attachments();
  Experiment b = Experiment::resume(earlier, config::ExperimentConfig());
  EXPECT_EQ(agent_digests(a), agent_digests(b));
  run_generations(a, 2);
  run_generations(b, 2);
  expect_same_archive(a.to_checkpoint().archive(), b.to_checkpoint().archive());
  EXPECT_EQ(agent_digests(a), agent_digests(b));
  // Those that left the buffers out (then too large) keep the archive and are not resumed.
  for (config::PbtAgentState& agent : *state.mutable_agents()) agent.clear_replay_buffer();
  state.set_buffers_omitted(true);
  earlier.set_emitter_state(state.SerializeAsString());
  try {
    Experiment::resume(earlier, config::ExperimentConfig());
    ADD_FAILURE() << "resumed without buffers";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("without their replay buffers"), std::string::npos) << error.what();
  }
}

TEST(PbtMe, Td3AgentsExploreWithTheirOwnNoise) {
  const std::string td3 = std::string(kAgents).insert(9, "kind: TD3 ");
  Experiment e = make_pbt(pbt_me("", td3), false);
  PopulationEmitter& p = population(e);
  run_generations(e, 1);
  const CandidateBatch explore = e.emitter->ask(1, *e.archive);
  ASSERT_EQ(explore.size(), 20);
  for (int i = 0; i < 20; ++i) {
    const double noise = p.agents()[i / 2].hyperparameters().exploration_noise;
    EXPECT_FLOAT_EQ(explore.exploration_of(i), static_cast<float>(noise));
    EXPECT_GE(noise, 0);
    EXPECT_LE(noise, 0.2);  // Table 8
  }
  e.emitter->tell(1, explore, evaluate(e, explore, 1), *e.archive);
  run_generations(e, 3);
  EXPECT_EQ(p.iterations(), 2u);
}

TEST(Pbt, EvaluationsFillAPassiveArchiveAndDoNotCount) {
  Experiment e = make_pbt("pbt { " + std::string(kAgents) + " worst_fraction: 0.4 best_fraction: 0.1 }");
  PopulationEmitter& p = population(e);
  run_generations(e, 2);  // init, explore
  const CandidateBatch evaluate_batch = e.emitter->ask(2, *e.archive);
  ASSERT_EQ(evaluate_batch.size(), 10);  // the agents only
  EXPECT_EQ(e.emitter->counted_evaluations(evaluate_batch), 0);
  const Evaluations evaluated = evaluate(e, evaluate_batch, 2);
  EXPECT_GT(evaluated.steps[0], 0);
  // Evaluations are not interactions for PBT.
  EXPECT_EQ(e.emitter->counted_environment_steps(evaluate_batch, evaluated), 0u);
  e.emitter->tell(2, evaluate_batch, evaluated, *e.archive);
  EXPECT_GT(e.archive->filled(), 0);
  for (int cell : e.archive->filled_cells()) EXPECT_EQ(p.elite_genes(cell), nullptr);  // nothing kept
}

std::string error_of(const std::string& config) {
  try {
    Experiment::create(parse_config_text(config, "test"));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(PbtMe, BadSettingsAreRefusedNamingTheField) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {pbt_me("", "agents { population: 0 }"), "emitter.pbt_me.agents.population"},
      {pbt_me("", "agents { population: 10 exploration_episodes: 0 }"), "emitter.pbt_me.agents.exploration_episodes"},
      {pbt_me("", "agents { population: 10 discount { low: 0.95 high: 0.9 } }"),
       "emitter.pbt_me.agents.discount is empty"},
      {pbt_me("", "agents { population: 10 discount { low: 0.95 } }"), "emitter.pbt_me.agents.discount needs both"},
      {pbt_me("", "agents { population: 10 discount { low: 0.9 high: 1.5 } }"), "emitter.pbt_me.agents.discount must lie"},
      {pbt_me("", "agents { population: 10 critic_learning_rate { low: 0 high: 0.001 } }"),
       "emitter.pbt_me.agents.critic_learning_rate must lie"},
      {pbt_me("", "agents { population: 10 soft_tau_update: 0 }"), "emitter.pbt_me.agents.soft_tau_update"},
      {"pbt_me { agents { population: 4 } }", "emitter.pbt_me.worst_fraction 0.200000 of 4 agents replaces none"},
      {"pbt_me { agents { population: 9 } }", "emitter.pbt_me.best_fraction leaves no agent to copy"},
      {"pbt_me { agents { population: 10 } worst_fraction: 0.4 best_fraction: 0.4 archive_fraction: 0.4 }",
       "emitter.pbt_me.archive_fraction"},
      {pbt_me("iso_sigma: -1"), "emitter.pbt_me.iso_sigma"},
      {"pbt { agents { population: 5 } }", "emitter.pbt.best_fraction leaves no agent to copy"},
  };
  for (const auto& [emitter, expected] : cases) {
    const std::string e = error_of(pbt_config(emitter));
    EXPECT_NE(e.find(expected), std::string::npos) << emitter << " -> " << e;
  }
  // The agents' task: an MDP, with the policy head of the agents' kind.
  EXPECT_NE(error_of(pbt_config(pbt_me(), false)).find("emitter.pbt_me.agents.kind SAC needs task.robot.policy_head TANH_GAUSSIAN"),
            std::string::npos);
  EXPECT_NE(error_of(pbt_config(pbt_me("", std::string(kAgents).insert(9, "kind: TD3 ")), true))
                .find("agents.kind TD3 needs task.robot.policy_head DETERMINISTIC"),
            std::string::npos);
  EXPECT_NE(error_of("name: \"x\" task { name: \"arm\" arm { dof: 10 } } archive { grid { shape: [4, 4] } } emitter { " +
                     pbt_me() + " } budget { max_evaluations: 10 }")
                .find("emitter.pbt_me trains RL agents and needs a task that is a Markov decision process"),
            std::string::npos);
  // PGA-ME refuses SAC's head.
  EXPECT_NE(error_of(pbt_config("pga_me { }")).find("TANH_GAUSSIAN is SAC's"), std::string::npos);
}

TEST(PbtMe, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("pbt_me", kPbtMe);
  expect_resumes_exactly("pbt", kPbt);
}

}  // namespace
}  // namespace qdfleet
