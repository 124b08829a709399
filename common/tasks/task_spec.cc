#include "common/tasks/task_spec.h"

#include "common/config_error.h"
#include "common/rng.h"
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

Eigen::MatrixXf initial_genotypes(const TaskSpec& spec, int count, Rng& rng) {
  Eigen::MatrixXf x(spec.genotype_dim, count);
  for (int j = 0; j < count; ++j)
    for (int k = 0; k < spec.genotype_dim; ++k)
      x(k, j) = spec.init_lower[k] + (spec.init_upper[k] - spec.init_lower[k]) * static_cast<float>(rng.uniform());
  return x;
}

}  // namespace qdfleet
