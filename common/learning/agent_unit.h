// An agent's shape and hyperparameters as a train unit carries them
// (proto/lcm/train_unit_t.lcm), for the master that sends the unit and the worker that
// trains it.
#pragma once

#include "common/learning/agent.h"
#include "qdwire/train_unit_t.hpp"

namespace qdfleet {

// Fills the unit's shape and hyperparameter fields.
void write_agent_fields(const AgentShape& shape, const AgentHyperparameters& hyperparameters,
                        qdwire::train_unit_t& unit);
// The shape and hyperparameters a (well_formed) unit names. Throws std::invalid_argument on
// a hyperparameter count that is not AgentHyperparameters::kCount.
AgentShape agent_shape_of(const qdwire::train_unit_t& unit);
AgentHyperparameters agent_hyperparameters_of(const qdwire::train_unit_t& unit);

}  // namespace qdfleet
