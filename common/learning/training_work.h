// One generation's agent training (PBT, PBT-ME), handed to the master to spread over the
// fleet (scheduler.agents_on_workers) instead of being done inside the emitter's tell():
// job i trains agent job(i).agent for job(i).steps steps keyed job(i).key, from its state
// now (Agent::train(0, steps, key)). Whoever trains an agent gets the same learner: the
// master's threads in place, the master's threads on a copy (a backup of a worker's job),
// or a worker from the agent's bytes; set_learner() takes the first result of a job
// and apply() loads them all once every job is done.
//
// Thread safety: train_in_place and train_copy may run on any threads for distinct jobs
// while the io thread sets learners; nothing else may touch the agents until apply().
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/learning/agent.h"

namespace qdfleet {

class TrainingWork {
 public:
  struct Job {
    int agent = 0;
    int steps = 0;
    uint64_t key = 0;
  };
  // buffer_origins[a]: the agent whose buffer agent a's was (before this generation's
  // transitions) at the last training: a itself unless a became a copy of another.
  TrainingWork(std::vector<Agent>& agents, AgentShape shape, std::vector<Job> jobs, std::vector<int> buffer_origins,
               std::vector<int64_t> added_before);

  int size() const { return static_cast<int>(jobs_.size()); }
  const Job& job(int i) const { return jobs_[static_cast<size_t>(i)]; }
  const Agent& agent_of(int i) const { return agents_[static_cast<size_t>(job(i).agent)]; }
  const AgentShape& shape() const { return shape_; }
  int population() const { return static_cast<int>(agents_.size()); }
  int buffer_origin(int agent) const { return origins_[static_cast<size_t>(agent)]; }
  // Transitions agent a's buffer had before this generation's were added.
  int64_t added_before(int agent) const { return added_before_[static_cast<size_t>(agent)]; }

  // Trains job i's agent where it is and marks the job done (a job no one else takes).
  void train_in_place(int i);
  // Job i's trained learner, computed on a copy of its agent (the agent stays as it is);
  // empty when the job got its result meanwhile (checked every kStepsPerCheck steps).
  std::string train_copy(int i) const;
  static constexpr int kStepsPerCheck = 25;
  // Takes `learner` as job i's result unless it has one; returns whether it was taken.
  bool set_learner(int i, std::string learner);
  bool done(int i) const { return state_[static_cast<size_t>(i)].load() == kDone; }
  bool complete() const;
  // Loads every result set by set_learner into its agent. Throws std::runtime_error naming
  // the agent when one is not a learner of the agents' shape (the agent keeps its state).
  void apply();

 private:
  enum : uint8_t { kOpen = 0, kClaimed = 1, kDone = 2 };
  std::vector<Agent>& agents_;
  AgentShape shape_;
  std::vector<Job> jobs_;
  std::vector<int> origins_;
  std::vector<int64_t> added_before_;
  std::unique_ptr<std::atomic<uint8_t>[]> state_;
  std::vector<std::string> learners_;  // set_learner's, empty for jobs trained in place
};

}  // namespace qdfleet
