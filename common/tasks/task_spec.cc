#include "common/tasks/task_spec.h"

#include "common/config_error.h"
#include "common/tasks/external_task.h"
#include "common/tasks/task_table.h"

namespace qdfleet {

TaskSpec make_task_spec(const config::TaskConfig& config) {
  if (config.has_external()) {
    TaskSpec spec = external_task_spec(config);
    if (config.has_qd_offset()) spec.qd_offset = config.qd_offset();
    return spec;
  }
  const TaskRow& row = find_task(config.name());
  if (config.has_plugin() && row.family != TaskFamily::kPlugin)
    throw ConfigError("task.plugin: options of a plugin's task; '" + row.name + "' is a built-in task");
  TaskSpec spec = row.spec(config);
  if (config.has_qd_offset()) spec.qd_offset = config.qd_offset();
  return spec;
}

}  // namespace qdfleet
