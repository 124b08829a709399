// What the emitter tests share: small arm experiments from an emitter's config text, and
// the master's loop without the fleet (ask, score here with the seeds the master would
// give, tell).
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "common/config_error.h"
#include "master/emitters/emitter_capabilities.h"
#include "master/emitters/policy_gradient.h"
#include "master/emitters/registry.h"
#include "master/run/experiment.h"
#include "master/run/experiment_config.h"
#include "master/run/generation.h"
#include "common/tasks/evaluator.h"
#include "worker/evaluators/evaluator_registry.h"

namespace qdfleet {
namespace fixture {

// An arm experiment of `dof` genes, grid 12 x 12, seed 9, with `emitter` as its algorithm;
// an ant_uni one of 12-step episodes and 8-8 policies, grid 3^4, for the deep-RL emitters,
// which need a Markov decision process.
inline std::string config_text(const std::string& emitter, int dof = 10, uint64_t evals = 4000) {
  const bool mdp = emitter.rfind("pga_me", 0) == 0 || emitter.rfind("qd_pg", 0) == 0 || emitter.rfind("pbt", 0) == 0;
  const std::string task = mdp
      ? "task { name: \"ant_uni\" robot { episode_length: 12 hidden_sizes: [8, 8] } } "
        "archive { grid { shape: [3, 3, 3, 3] } }"
      : "task { name: \"arm\" arm { dof: " + std::to_string(dof) + " } } archive { grid { shape: [12, 12] } }";
  return "name: \"t\" seed: 9 " + task + " emitter { " + emitter +
         " } budget { max_evaluations: " + std::to_string(evals) +
         " } output { checkpoint_every: 0 }";
}

inline Experiment make(const std::string& emitter, int dof = 10, uint64_t evals = 4000) {
  return Experiment::create(parse_config_text(config_text(emitter, dof, evals), "test"));
}

// Scores a batch here, with the seeds the master would give it; with the step counts and
// the trajectories a worker would send.
inline Evaluations evaluate(const Experiment& e, const CandidateBatch& c, uint64_t generation) {
  std::unique_ptr<Evaluator> ev = make_evaluator(e.config.task());
  const int n = c.size();
  const Eigen::MatrixXf g = c.genotypes();
  std::vector<int64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = episode_seed(e.config.seed(), generation, i);
  Evaluations r;
  r.fitness.resize(n);
  r.descriptors.resize(e.spec.descriptor_dim, n);
  r.valid.assign(n, 0);
  if (e.spec.episode_length > 0) r.steps.assign(n, 0);
  if (!capability<LearnsFromTrajectories>(*e.emitter) || !c.trajectories_wanted()) {
    ev->evaluate(g.data(), n, seeds.data(), r.fitness.data(), r.descriptors.data(), r.valid.data(),
                 r.steps.empty() ? nullptr : r.steps.data());
    return r;
  }
  std::vector<float> rows;
  std::vector<uint8_t> terminated(n);
  std::vector<float> exploration(n);
  for (int i = 0; i < n; ++i) exploration[i] = c.exploration_of(i);
  ev->evaluate_recording(g.data(), n, seeds.data(), exploration.data(), r.fitness.data(), r.descriptors.data(),
                         r.valid.data(), rows, r.steps.data(), terminated.data());
  r.trajectories = split_trajectories(rows, e.spec.mdp.shape(), r.steps, terminated);
  return r;
}

// What the master does, without the fleet: up to `generations` generations, until the
// budget is spent.
inline void run_local(Experiment& e, uint64_t generations) {
  const Scoring score = [&e](const CandidateBatch& c, uint64_t generation) { return evaluate(e, c, generation); };
  for (uint64_t k = 0; k < generations && !e.finished(); ++k) run_generation(e, score, e.remaining_evaluations());
}

// `generations` generations of ask, evaluate here and tell, whatever the budget.
inline void run_generations(Experiment& e, int generations) {
  const Scoring score = [&e](const CandidateBatch& c, uint64_t generation) { return evaluate(e, c, generation); };
  for (int k = 0; k < generations; ++k) run_generation(e, score, UINT64_MAX);
}

// The policy-gradient emitter `emitter`: with its children deferred (as the master spreads
// them over the fleet) and computed in any order, each generation's candidates, and so the
// archive and the learners, are those of the emitter that computes them itself.
inline void expect_deferred_children_are_the_same(const std::string& emitter) {
  Experiment own = make(emitter, 10, 4000), deferred = make(emitter, 10, 4000);
  DefersPolicyGradients* deferring = capability<DefersPolicyGradients>(*deferred.emitter);
  ASSERT_NE(deferring, nullptr);
  deferring->defer_policy_gradients(true);
  for (int g = 0; g < 4; ++g) {
    const CandidateBatch a = own.emitter->ask(own.generation, *own.archive);
    CandidateBatch b = deferred.emitter->ask(deferred.generation, *deferred.archive);
    std::shared_ptr<PolicyGradientWork> work = deferring->take_policy_gradient_work();
    if (g < 1) {
      EXPECT_EQ(work, nullptr) << "nothing to learn from yet";
    } else {
      ASSERT_NE(work, nullptr);
      ASSERT_GT(work->size(), 0);
      EXPECT_EQ(b.genotype(work->job(0).candidate), work->parents().col(0)) << "the parent holds the child's place";
      for (int i = work->size() - 1; i >= 0; --i) work->set_child(i, work->compute(i));
      ASSERT_TRUE(work->complete());
      work->write_children(b);
    }
    ASSERT_EQ(a.genotypes(), b.genotypes()) << "generation " << g;
    own.emitter->tell(own.generation, a, evaluate(own, a, own.generation), *own.archive);
    deferred.emitter->tell(deferred.generation, b, evaluate(deferred, b, deferred.generation), *deferred.archive);
    own.generation += 1;
    deferred.generation += 1;
  }
  EXPECT_EQ(own.emitter->save_state(), deferred.emitter->save_state());
}

// An emitter's settings text ("name { ... }") with `extra` settings added inside it.
inline std::string with_settings(const std::string& emitter, const std::string& extra) {
  std::string s = emitter;
  s.insert(s.size() - 1, extra + " ");
  return s;
}

// The deep-RL emitter `name` (e.g. "pga_me") must refuse the arm and the open-loop hexapod
// with a ConfigError that says why.
inline void expect_refuses_tasks_that_are_not_mdps(const std::string& name) {
  for (const std::string task : {"name: \"arm\" arm { dof: 10 } } archive { grid { shape: [4, 4] }",
                                 "name: \"hexapod_omni\" robot { } } archive { grid { shape: [4, 4] }"}) {
    try {
      Experiment::create(parse_config_text("name: \"x\" task { " + task + " } emitter { " + name +
                                               " { } } budget { max_evaluations: 10 }", "test"));
      ADD_FAILURE() << name << " accepted " << task;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("emitter." + name + " needs a task that is a Markov decision process"),
                std::string::npos)
          << e.what();
    }
  }
}

// Each of `bad` (settings of the deep-RL emitter `name` on ant_uni) must be refused with a
// ConfigError that names the emitter's settings.
inline void expect_bad_settings_refused(const std::string& name, const std::vector<std::string>& bad) {
  for (const std::string& b : bad) {
    try {
      Experiment::create(parse_config_text(
          "name: \"b\" task { name: \"ant_uni\" robot { } } archive { grid { shape: [3, 3, 3, 3] } } "
          "emitter { " + name + " { " + b + " } } budget { max_evaluations: 10 }", "test"));
      ADD_FAILURE() << b << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("emitter." + name), std::string::npos) << e.what();
    }
  }
}

inline void expect_same_archive(const checkpoint::Archive& a, const checkpoint::Archive& b) {
  ASSERT_EQ(a.filled_cells_size(), b.filled_cells_size());
  for (int i = 0; i < a.filled_cells_size(); ++i) ASSERT_EQ(a.filled_cells(i), b.filled_cells(i));
  for (int i = 0; i < a.fitness_size(); ++i) ASSERT_EQ(a.fitness(i), b.fitness(i));
  for (int i = 0; i < a.descriptors_size(); ++i) ASSERT_EQ(a.descriptors(i), b.descriptors(i));
  ASSERT_EQ(a.genotypes_size(), b.genotypes_size());
  for (int i = 0; i < a.genotypes_size(); ++i) ASSERT_EQ(a.genotypes(i), b.genotypes(i));
}

// The message of the ConfigError that building `emitter` throws ("" when it builds).
inline std::string config_error_of(const std::string& emitter) {
  try {
    make(emitter);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// Small settings of every algorithm, as the tests run them.
inline const char* const kMemes = "memes { emitters: 4 es { population: 16 } max_stale: 3 }";
inline const char* const kMemesAll = "memes { emitters: 4 es { population: 16 } offer_samples: true }";
inline const char* const kEs = "es { es { population: 20 } }";
inline const char* const kNsEs = "es { objective: NOVELTY es { population: 20 } }";
inline const char* const kNsrEs = "es { objective: NOVELTY_FITNESS es { population: 20 } }";
inline const char* const kNsraEs = "es { objective: ADAPTIVE es { population: 20 } stagnation_generations: 3 }";
inline const char* const kMeEs = "me_es { es { population: 20 } switch_every: 3 }";
inline const char* const kMeSampling = "me_sampling { map_elites { batch_size: 16 } samples: 4 }";
inline const char* const kPgaMe =
    "pga_me { batch_size: 10 learner { pg_training_steps: 4 critic_training_steps: 6 critic_hidden: [16, 16] "
    "transitions_batch_size: 32 replay_buffer_size: 300 } }";
inline const char* const kQdPg =
    "qd_pg { quality_pg_batch_size: 4 diversity_pg_batch_size: 3 ga_batch_size: 3 "
    "learner { pg_training_steps: 4 critic_training_steps: 6 critic_hidden: [16, 16] "
    "transitions_batch_size: 32 replay_buffer_size: 300 } archive_max_size: 50 }";
// TD3 agents: the fixture's task has the deterministic policy head.
inline const char* const kPbtMe =
    "pbt_me { agents { kind: TD3 population: 10 training_steps: 5 exploration_episodes: 1 transitions_batch_size: 16 "
    "critic_hidden: [16, 16] replay_buffer_size: 300 } offspring: 4 worst_fraction: 0.2 best_fraction: 0.2 "
    "archive_fraction: 0.2 }";
inline const char* const kPbt =
    "pbt { agents { kind: TD3 population: 5 training_steps: 5 exploration_episodes: 1 transitions_batch_size: 16 "
    "critic_hidden: [16, 16] replay_buffer_size: 300 } worst_fraction: 0.4 best_fraction: 0.2 }";
inline const char* const kMapElites = "map_elites { batch_size: 32 }";
inline const char* const kCmaMe = "cma_me { pool_size: 3 batch_size: 8 }";
inline const char* const kCmaMae = "cma_me { pool_size: 3 batch_size: 8 archive_learning_rate: 0.1 min_threshold: -0.5 }";

// `settings` select the algorithm `member` (its member of EmitterConfig's kind): 8
// generations straight, and 4 checkpointed, resumed and run 4 more, end with the same
// archive and emitter state. Every algorithm's test calls it for each of its variants
// (tests/layout/source_rules.sh fails an algorithm without one).
inline void expect_resumes_exactly(const std::string& member, const std::string& settings) {
  SCOPED_TRACE(settings);
  Experiment straight = make(settings);
  ASSERT_EQ(EmitterRegistry::instance().choose(straight.config.emitter()).row->field->name(), member);
  run_local(straight, 8);
  Experiment first = make(settings);
  run_local(first, 4);
  const std::string bytes = first.to_checkpoint().SerializeAsString();
  checkpoint::Checkpoint cp;
  ASSERT_TRUE(cp.ParseFromString(bytes));
  Experiment resumed = Experiment::resume(cp, config::ExperimentConfig());
  run_local(resumed, 4);
  expect_same_archive(straight.to_checkpoint().archive(), resumed.to_checkpoint().archive());
  EXPECT_EQ(straight.emitter->save_state(), resumed.emitter->save_state());
}

}  // namespace fixture
}  // namespace qdfleet
