#include "worker/variation_handler.h"

#include <Eigen/Core>
#include <algorithm>
#include <exception>
#include <mutex>
#include <vector>

#include "common/config_error.h"
#include "common/learning/policy_improvement.h"
#include "common/tasks/task_spec.h"
#include "common/wire/variation_unit.h"
#include "proto/config.pb.h"

namespace qdfleet {

namespace {

// An answer to `unit` from `worker_id` with no children yet.
qdwire::variation_result_t answer_to(const qdwire::variation_unit_t& unit, const std::string& worker_id,
                                     int32_t status) {
  qdwire::variation_result_t r{};
  r.run_id = unit.run_id;
  r.epoch = unit.epoch;
  r.unit_id = unit.unit_id;
  r.worker_id = worker_id;
  r.genotype_dim = unit.genotype_dim;
  r.status = status;
  return r;
}

}  // namespace

std::string VariationHandler::add_learner(const qdwire::learner_chunk_t& chunk) {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  return replica_.add(chunk);
}

qdwire::variation_result_t VariationHandler::vary(const qdwire::variation_unit_t& unit,
                                                  const std::string& worker_id) {
  qdwire::variation_result_t r = answer_to(unit, worker_id, qdwire::variation_result_t::STATUS_OK);
  try {
    config::TaskConfig task;
    if (!task.ParseFromArray(unit.task_config.data(), unit.task_config_size))
      throw ConfigError("undecodable task config");
    const TaskSpec spec = make_task_spec(task);
    if (!spec.is_mdp() || spec.genotype_dim != unit.genotype_dim)
      throw ConfigError("the unit's genotypes are not policies of task '" + spec.name + "'");
    const TaskSpec::Mdp& mdp = spec.mdp;
    const nn::Mlp<float> policy_net = policy_network(mdp.obs_dim, mdp.policy_hidden, mdp.action_dim);
    const nn::Mlp<float> critic_net = critic_network(
        mdp.obs_dim, mdp.action_dim, std::vector<int>(unit.critic_hidden.begin(), unit.critic_hidden.end()));
    if (unit.buffer_capacity > LearnerReplica::kMaxObservationFloats / mdp.obs_dim)
      throw ConfigError("a replay buffer of " + std::to_string(unit.buffer_capacity) +
                        " transitions is more than a worker replicates (" +
                        std::to_string(LearnerReplica::kMaxObservationFloats) + " floats of observations)");
    const std::vector<int> learners(unit.learner.begin(), unit.learner.end());
    std::shared_lock<std::shared_mutex> lock(mutex_);
    const LearnerReplica::Missing missing =
        replica_.missing(unit.run_id, unit.generation, learners, unit.buffer_added, unit.buffer_capacity,
                         variation_unit::kMaxMissingRanges);
    if (!missing.empty()) {
      r.status = qdwire::variation_result_t::STATUS_STALE;
      for (const auto& [first, count] : missing.observations) {
        r.missing_first.push_back(first);
        r.missing_count.push_back(count);
      }
      r.n_missing = static_cast<int32_t>(r.missing_first.size());
      r.missing_critics.assign(missing.critics.begin(), missing.critics.end());
      r.n_missing_critics = static_cast<int32_t>(r.missing_critics.size());
      ++stale_;
      return r;
    }
    if (replica_.width() != mdp.obs_dim) throw ConfigError("the learners' observations are not the task's");
    for (int l : learners)
      if (replica_.critic_size(l) != critic_net.parameter_count())
        throw ConfigError("the learners' critics are not of the unit's shape");
    PolicyImprovement p{&policy_net, &critic_net, nullptr, unit.steps, unit.learning_rate, unit.batch_size,
                        std::min(unit.buffer_added, unit.buffer_capacity),
                        [this](int64_t slot) { return replica_.observation(slot); }};
    const int g = unit.genotype_dim;
    r.children.resize(static_cast<size_t>(unit.count) * g);
    for (int i = 0; i < unit.count; ++i) {
      p.critic = replica_.critic(unit.learner[i]);
      const Eigen::VectorXf parent = Eigen::Map<const Eigen::VectorXf>(unit.parents.data() + static_cast<size_t>(i) * g, g);
      const Eigen::VectorXf child = improve_policy(p, parent, static_cast<uint64_t>(unit.key[i]));
      std::copy_n(child.data(), g, r.children.begin() + static_cast<std::ptrdiff_t>(i) * g);
    }
    r.count = unit.count;
    r.n_child_values = static_cast<int32_t>(r.children.size());
    children_computed_ += unit.count;
  } catch (const std::exception& e) {
    r = answer_to(unit, worker_id, qdwire::variation_result_t::STATUS_BAD_UNIT);
    r.error = e.what();
  }
  return r;
}

}  // namespace qdfleet
