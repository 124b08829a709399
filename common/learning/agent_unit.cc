#include "common/learning/agent_unit.h"

namespace qdfleet {

void write_agent_fields(const AgentShape& shape, const AgentHyperparameters& hyperparameters,
                        qdwire::train_unit_t& m) {
  m.kind = shape.kind == AgentKind::kTd3 ? 1 : 0;
  m.obs_dim = shape.obs_dim;
  m.action_dim = shape.action_dim;
  m.state_dim = shape.state_dim;
  m.policy_hidden.assign(shape.policy_hidden.begin(), shape.policy_hidden.end());
  m.n_policy_hidden = static_cast<int32_t>(m.policy_hidden.size());
  m.critic_hidden.assign(shape.critic_hidden.begin(), shape.critic_hidden.end());
  m.n_critic_hidden = static_cast<int32_t>(m.critic_hidden.size());
  m.batch_size = shape.batch_size;
  m.tau = shape.tau;
  m.buffer_capacity = shape.buffer_capacity;
  m.hyperparameters = hyperparameters.values();
  m.n_hyperparameters = static_cast<int32_t>(m.hyperparameters.size());
}

AgentShape agent_shape_of(const qdwire::train_unit_t& u) {
  AgentShape s;
  s.kind = u.kind == 1 ? AgentKind::kTd3 : AgentKind::kSac;
  s.obs_dim = u.obs_dim;
  s.action_dim = u.action_dim;
  s.state_dim = u.state_dim;
  s.policy_hidden.assign(u.policy_hidden.begin(), u.policy_hidden.end());
  s.critic_hidden.assign(u.critic_hidden.begin(), u.critic_hidden.end());
  s.batch_size = u.batch_size;
  s.tau = u.tau;
  s.buffer_capacity = u.buffer_capacity;
  return s;
}

AgentHyperparameters agent_hyperparameters_of(const qdwire::train_unit_t& u) {
  return AgentHyperparameters::from_values(u.hyperparameters);
}

}  // namespace qdfleet
