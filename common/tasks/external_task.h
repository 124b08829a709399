// External tasks: evaluated outside qdfleet's programs (a Python function served by
// qdfleet.serve, or run in-process by qdfleet.run), with their shape declared by the config
// (task.external), so that a master runs them with nothing but the config and hands their
// units to the workers that announce "name@version".
#pragma once

#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"

namespace qdfleet {

// The spec task.external declares. Throws ConfigError when the name is a built-in or a
// loaded plugin's task, the config also sets another task's options, or the shape is
// impossible (the rule it breaks, by field).
TaskSpec external_task_spec(const config::TaskConfig& config);

}  // namespace qdfleet
