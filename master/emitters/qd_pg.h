// QD-PG (Pierrot et al. 2022), as QDax builds it from a quality-PG, a diversity-PG and an
// isoline emitter, and PBT-ME compares with it (PBT-ME Alg. 5, Table 6). Two TD3 learners
// share one replay buffer: the quality learner learns from the task's rewards, the
// diversity learner from novelty rewards, the novelty of each transition's state descriptor
// against a state archive (master/emitters/state_archive.h). Generation 0 (or one that
// finds the archive empty) draws random policies. Afterwards a generation is
//   * quality_pg_batch_size - 1 uniformly drawn elites, each after pg_training_steps Adam
//     steps on -Q1(s, pi(s)) of the quality critic, then the quality greedy actor;
//   * diversity_pg_batch_size - 1 elites improved likewise against the diversity critic,
//     then the diversity greedy actor;
//   * ga_batch_size isoline children of uniformly drawn elites.
// tell() inserts the evaluations, appends the valid ones' transitions to the buffer and
// their state descriptors to the state archive (one batch, candidate then step order), then trains
// each learner critic_training_steps TD3 steps (the diversity learner's batches relabelled
// with novelty rewards against the updated state archive). Without transitions yet, every
// child is an isoline one.
//
// Every draw is keyed: the variation of generation g by (seed, g), a PG child's batches by
// (seed, kind, g, j, step), training step i of generation g by (seed, kind, g, i).
#pragma once

#include <string>

#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "master/emitters/emitter_capabilities.h"
#include "common/learning/replay_buffer.h"
#include "master/emitters/state_archive.h"
#include "common/learning/td3.h"
#include "proto/emitters/qd_pg.pb.h"

namespace qdfleet {

class QdPgEmitter final : public Emitter, public LearnsFromTrajectories, public DefersPolicyGradients {
 public:
  using Config = config::QdPg;
  static constexpr bool kAsynchronous = false;  // the critics train between generations
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);
  static StateArchiveSettings state_archive_settings(const Config& config);

  // Throws ConfigError when the task is not a Markov decision process (spec.mdp).
  QdPgEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);

  std::string save_state() const override;
  void load_state(const std::string& state) override;

  const Td3& quality() const { return quality_; }
  const Td3& diversity() const { return diversity_; }
  const ReplayBuffer& buffer() const { return buffer_; }
  const StateArchive& state_archive() const { return states_; }
  int batch_size() const;

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override;

  config::QdPg config_;
  TaskSpec spec_;
  uint64_t seed_;
  int threads_;
  Td3 quality_, diversity_;
  ReplayBuffer buffer_;
  StateArchive states_;
};

}  // namespace qdfleet
