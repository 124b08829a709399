// PGA-MAP-Elites (Nilsson & Cully 2021; MEMES Table 2; PBT-ME Alg. 3 and Table 5; QDax's
// PGA-ME emitter). Generation 0 (or any generation that finds the archive empty) draws
// random policies as the task initialises them. Afterwards each generation asks for
// batch_size offspring:
//   * round(batch_size * (1 - proportion_pg)) isoline children of uniformly drawn elites;
//   * the rest but one: policy-gradient children, each a uniformly drawn elite after
//     pg_training_steps Adam steps (fresh moments) on -Q1(s, pi(s)) against the current
//     critic (Td3::improve_policy), computed on the master's threads;
//   * the greedy actor.
// tell() inserts the evaluations, appends the trajectories of the valid ones to the replay
// buffer in candidate order, then runs critic_training_steps TD3 steps (Td3::train_step:
// critics every step, greedy actor and targets every policy_delay-th). Evaluations are the
// policies' own, deterministic (no exploration noise).
//
// Every draw is keyed: the variation of generation g by (seed, g), the PG child j's batches
// by (seed, g, j, step), the training step i of generation g by (seed, g, i). Nothing depends
// on the thread count or on the order results arrive in.
#pragma once

#include <memory>
#include <string>

#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "master/emitters/emitter_capabilities.h"
#include "common/learning/replay_buffer.h"
#include "common/learning/td3.h"
#include "proto/emitters/pga_me.pb.h"
#include "proto/emitters/td3_learner.pb.h"

namespace qdfleet {

class PgaMeEmitter final : public Emitter, public LearnsFromTrajectories, public DefersPolicyGradients {
 public:
  using Config = config::PgaMe;
  static constexpr bool kAsynchronous = false;  // the critic trains between generations
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);

  // Throws ConfigError when the task is not a Markov decision process (spec.mdp).
  PgaMeEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);

  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const Td3& learner() const { return td3_; }
  const ReplayBuffer& buffer() const { return buffer_; }
  // Offspring kinds of a full generation.
  int isoline_children() const { return isoline_children_; }
  int pg_children() const { return config_.batch_size() - isoline_children_ - 1; }

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  config::PgaMe config_;
  config::Td3Learner learner_;
  TaskSpec spec_;
  uint64_t seed_;
  int isoline_children_;
  int threads_;
  Td3 td3_;
  ReplayBuffer buffer_;
};

}  // namespace qdfleet
