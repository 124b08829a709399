// PBT-MAP-Elites and PBT (Pierrot & Flajolet, Alg. 1, Sec. 3, Tables 1, 2, 7, 8; QDax's
// PBT-ME emitter), on the master's threads. A population of SAC or TD3 agents
// (common/learning/agent.h) and, for PBT-ME, a MAP-Elites archive whose elites are agents.
//
// Generations come in phases; one iteration of Alg. 1 is an explore and an evaluate
// generation:
//   init (generation 0): the P agents and, for PBT-ME, `offspring` more random agents,
//     evaluated; every one offered; the P agents' trajectories start their buffers.
//   explore: each agent's exploration_episodes exploring episodes (TD3: its exploration
//     noise; SAC: its own policy's scale), whose transitions go into its buffer and nowhere
//     else; then training_steps training steps of every agent, in parallel (or, deferred,
//     by the caller: TrainingWork, scheduler.agents_on_workers).
//   evaluate: the agents, and `offspring` isoline children of uniformly drawn elites (over
//     the policy, the critics and SAC's log temperature, one line draw a child, the first
//     parent's hyperparameters), evaluated once, deterministically, and offered.
// After init and every evaluate generation comes the population update (pbt_selection.h):
// copies of the best with new hyperparameters for the worst, and (PBT-ME) archive elites with
// new hyperparameters, keeping their buffers, for archive_fraction of the others. Agents that
// adopt an elite start their optimisers and targets afresh (elites keep neither); copies keep
// everything.
//
// Differences from QDax, on purpose: exploration runs in whole episodes between training
// phases (QDax interleaves one step of 250 environments with 250 gradient steps), TD3 agents
// train with the discount they drew, and the population update takes exactly the paper's
// counts (QDax's thresholds replace one fewer worst agent and one more from the archive).
//
// Every draw is keyed by (seed, generation, agent or child): nothing depends on threads or
// on the order results arrive in.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "master/emitters/emitter_capabilities.h"
#include "master/emitters/pbt_selection.h"
#include "common/learning/agent.h"
#include "proto/emitters/pbt.pb.h"

namespace qdfleet {

// What PBT-ME and PBT share, from their configs.
struct PopulationSettings {
  config::PbtAgents agents;
  int offspring = 0;
  double iso_sigma = 0, line_sigma = 0;
  PbtCounts counts;
  HyperparameterRanges ranges;
  bool passive_archive = false;  // PBT: the evaluations do not count
};

class PopulationEmitter : public Emitter,
                          public LearnsFromTrajectories,
                          public DefersTraining,
                          public HasAttachments {
 public:
  // Throws ConfigError when the task is not an MDP or its policy head is not the agents'.
  PopulationEmitter(PopulationSettings settings, const TaskSpec& spec, uint64_t seed, const std::string& where);

  int counted_evaluations(const CandidateBatch& candidates) const override;
  uint64_t counted_environment_steps(const CandidateBatch& candidates, const Evaluations& evaluations) const override;
  std::string save_state() const override;
  void load_state(const std::string& state) override;
  // Each agent's replay buffer (gigabytes at the paper's sizes).
  std::vector<std::string> save_attachments() const override;
  void load_attachments(const std::vector<std::string_view>& attachments) override;

  const std::vector<Agent>& agents() const { return agents_; }
  uint64_t iterations() const { return iterations_; }
  // The agent genes of an archive cell's elite; null when the cell holds none.
  const AgentGenes* elite_genes(int cell) const;

  // The agents' shape and the memory the settings take (footprints).
  static AgentShape agent_shape(const config::PbtAgents& agents, const TaskSpec& spec);
  static EmitterFootprint population_footprint(const PopulationSettings& settings, const TaskSpec& spec);
  // The bytes of every agent's buffer when full.
  static uint64_t full_buffers_bytes(const config::PbtAgents& agents, const TaskSpec& spec);
  // Checks the agents' settings and builds the ranges; throws ConfigError naming the field.
  static HyperparameterRanges validate_agents(const config::PbtAgents& agents, const std::string& where);

 protected:
  CandidateBatch do_ask(uint64_t generation, const Archive& archive) override;
  InsertStats do_tell(uint64_t generation, const CandidateBatch& candidates, const Evaluations& evaluations,
                      Archive& archive) override;

 private:
  enum class Phase { kInit = 0, kExplore = 1, kEvaluate = 2 };

  int population() const { return static_cast<int>(agents_.size()); }
  bool keeps_elites() const { return settings_.offspring > 0 || settings_.counts.from_archive > 0; }
  AgentHyperparameters draw_hyperparameters(uint64_t generation, int agent) const;
  // Isoline children of the archive's elites: their policies into `batch`, their genes kept.
  void add_offspring(uint64_t generation, const Archive& archive, CandidateBatch& batch);
  // Offers candidates [0, n) (agents first, then the pending children), keeping the genes of
  // those that became elites.
  InsertStats offer(const CandidateBatch& candidates, const Evaluations& evaluations, Archive& archive);
  void update_population(uint64_t generation, const Archive& archive);
  void train_all(uint64_t generation);
  void reset_buffer_origins();

  PopulationSettings settings_;
  TaskSpec spec_;
  AgentShape shape_;
  uint64_t seed_;
  int threads_;
  bool buffers_pending_ = false;  // load_state left the buffers to load_attachments
  // For deferred training (TrainingWork): the agent whose buffer each agent's was at the
  // last training (its own unless it became a copy since).
  std::vector<int> buffer_origins_;
  std::vector<Agent> agents_;
  std::vector<double> last_fitness_;
  std::map<int, AgentGenes> elites_;  // by archive cell
  std::vector<AgentGenes> pending_;   // the genes of the children in the batch asked
  Phase phase_ = Phase::kInit;
  Phase asked_ = Phase::kInit;
  uint64_t iterations_ = 0;
};

class PbtMeEmitter final : public PopulationEmitter {
 public:
  using Config = config::PbtMe;
  static constexpr bool kAsynchronous = false;
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);
  PbtMeEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  static PopulationSettings settings(const Config& config, const std::string& where);
};

class PbtEmitter final : public PopulationEmitter {
 public:
  using Config = config::Pbt;
  static constexpr bool kAsynchronous = false;
  static void validate(const Config& config, const std::string& where);
  static EmitterFootprint footprint(const Config& config, const TaskSpec& spec);
  PbtEmitter(const Config& config, const TaskSpec& spec, uint64_t seed);
  static PopulationSettings settings(const Config& config, const std::string& where);
};

}  // namespace qdfleet
