// What the policy-gradient emitters (PGA-ME, QD-PG) share: their TD3 settings and the checks
// of them, the Markov decision process they need, and the policy-gradient children, computed
// on the master's threads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "master/archive/archive.h"
#include "master/learning/replay_buffer.h"
#include "master/learning/td3.h"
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

// `count` random policies as the task initialises them (uniform in its initialisation box),
// drawn from `rng` column by column.
Eigen::MatrixXf random_policies(const TaskSpec& spec, int count, Rng& rng);
// The genotypes of cells[first, first + count) of the archive, one column each.
Eigen::MatrixXf elites(const Archive& archive, const std::vector<int>& cells, int first, int count);

// One policy-gradient child: parent column `parent` improved against `critic`'s Q1
// (Td3::improve_policy), its batches drawn by `key`.
struct PolicyGradientJob {
  const Td3* critic;
  int parent;
  uint64_t key;
};
// The children of `jobs`, one column each, clipped to the task's genotype bounds. Each is
// computed on its own, so a child does not depend on `threads`; `keepalive` is called on the
// calling thread between children.
Eigen::MatrixXf policy_gradient_children(const std::vector<PolicyGradientJob>& jobs,
                                         const Eigen::MatrixXf& parents, const config::Td3Learner& learner,
                                         const ReplayBuffer& buffer, const TaskSpec& spec, int threads,
                                         const std::function<void()>& keepalive);

}  // namespace qdfleet
