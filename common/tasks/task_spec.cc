#include "common/tasks/task_spec.h"

#include "common/tasks/task_table.h"

namespace qdfleet {

TaskSpec make_task_spec(const config::TaskConfig& config) {
  TaskSpec spec = find_task(config.name()).spec(config);
  if (config.has_qd_offset()) spec.qd_offset = config.qd_offset();
  return spec;
}

}  // namespace qdfleet
