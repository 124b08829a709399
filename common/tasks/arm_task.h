// The planar arm (no physics; the fast benchmark): genotype x in [0, 1]^dof, fitness
// -std(x), descriptor = the end effector's position mapped to [0, 1]^2. Its evaluator is
// worker/evaluators/arm_evaluator.h.
#pragma once

#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"

namespace qdfleet {

// Throws ConfigError on a dof outside [1, 100000] or a negative noise deviation.
TaskSpec arm_task_spec(const config::TaskConfig& config);

}  // namespace qdfleet
