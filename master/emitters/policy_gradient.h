// What the policy-gradient emitters (PGA-ME, QD-PG) share: their TD3 settings and the checks
// of them, the Markov decision process they need, and the policy-gradient children, computed
// on the master's threads or the workers'.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "master/archive/archive.h"
#include "master/archive/candidate_batch.h"
#include "common/learning/replay_buffer.h"
#include "common/learning/td3.h"
#include "proto/emitters/td3_learner.pb.h"

namespace qdfleet {

// Throws ConfigError naming `where` (e.g. "emitter.qd_pg.learner") for a bad setting.
void validate_learner(const config::Td3Learner& learner, const std::string& where);
// The TD3 settings of a learner config for a task's policies.
Td3Settings td3_settings(const config::Td3Learner& learner, const TaskSpec& spec);
// Throws ConfigError when the task is not a Markov decision process (spec.mdp): `emitter`
// (e.g. "emitter.pga_me") needs one.
void require_mdp(const TaskSpec& spec, const std::string& emitter);
// Threads for the children: `configured`, or one per core for 0.
int learner_threads(uint32_t configured);

// The genotypes of cells[first, first + count) of the archive, one column each.
Eigen::MatrixXf elites(const Archive& archive, const std::vector<int>& cells, int first, int count);

// One generation's policy-gradient children: child i is parent i improved against learner
// learner(i)'s first critic (Td3::improve_policy), its batches drawn by key(i), clipped to the
// task's genotype bounds, and becomes candidate candidate(i) of the generation. Each child is
// a pure function of its parent, key, critic and the buffer, so it is the same whether the
// master's threads compute it (compute_all) or a worker does (the master's fleet variation,
// master/run/fleet_variation.h, sends what compute() needs and takes the answer with
// set_child()). The learners and the buffer must not change until the children are in.
class PolicyGradientWork {
 public:
  struct Job {
    int learner;     // index into learners
    int candidate;   // column of the generation's batch
    uint64_t key;
  };
  PolicyGradientWork(std::vector<const Td3*> learners, std::vector<Job> jobs, Eigen::MatrixXf parents,
                     const config::Td3Learner& settings, const ReplayBuffer& buffer, const TaskSpec& spec);

  int size() const { return static_cast<int>(jobs_.size()); }
  const Job& job(int i) const { return jobs_[static_cast<size_t>(i)]; }
  const Eigen::MatrixXf& parents() const { return parents_; }
  const std::vector<const Td3*>& learners() const { return learners_; }
  const ReplayBuffer& buffer() const { return buffer_; }
  const config::Td3Learner& settings() const { return settings_; }

  // Child i before clipping, as a worker computes it. Thread-safe.
  Eigen::VectorXf compute(int i) const;
  // Takes child i (unclipped); the first one given counts. One thread at a time.
  void set_child(int i, const Eigen::VectorXf& child);
  // Whether child i is in; safe to ask from any thread while set_child() runs.
  bool has_child(int i) const { return has_[static_cast<size_t>(i)].load() != 0; }
  bool complete() const { return missing_ == 0; }
  // Computes the children not given yet, on `threads` threads; `keepalive` is called on the
  // calling thread between children.
  void compute_all(int threads, const std::function<void()>& keepalive);
  // The clipped children (complete() only) into their columns of x, or into the bases of
  // their candidates of a batch made by CandidateBatch::from_genotypes (those it still holds).
  void write_children(Eigen::MatrixXf& x) const;
  void write_children(CandidateBatch& batch) const;

 private:
  std::vector<const Td3*> learners_;
  std::vector<Job> jobs_;
  Eigen::MatrixXf parents_, children_;
  config::Td3Learner settings_;
  const ReplayBuffer& buffer_;
  Eigen::VectorXf lower_, upper_;
  std::unique_ptr<std::atomic<uint8_t>[]> has_;
  int missing_;
};

// The children of `work` into their columns of x: at once on `threads` threads, or, with a
// `defer` (the master's fleet variation), later: x then holds each child's parent in its
// place and `defer` gets the work.
void vary_by_policy_gradients(std::shared_ptr<PolicyGradientWork> work, Eigen::MatrixXf& x, int threads,
                              const std::function<void()>& keepalive,
                              const std::function<void(std::shared_ptr<PolicyGradientWork>)>& defer);

}  // namespace qdfleet
