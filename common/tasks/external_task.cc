#include "common/tasks/external_task.h"

#include <cmath>
#include <string>

#include "common/config_error.h"
#include "common/tasks/task_table.h"

namespace qdfleet {

namespace {

// A per-gene field: none (`absent` for every gene), one value for every gene, or one each.
Eigen::VectorXf per_gene(const google::protobuf::RepeatedField<float>& values, int dim, float absent,
                         const std::string& field) {
  if (values.empty()) return Eigen::VectorXf::Constant(dim, absent);
  if (values.size() == 1) return Eigen::VectorXf::Constant(dim, values[0]);
  if (values.size() != dim)
    throw ConfigError(field + ": " + std::to_string(values.size()) + " values for a genotype of " +
                      std::to_string(dim) + " genes (give one value for every gene, or one each)");
  return Eigen::Map<const Eigen::VectorXf>(values.data(), dim);
}

}  // namespace

TaskSpec external_task_spec(const config::TaskConfig& config) {
  const std::string& name = config.name();
  if (!config.has_name() || name.empty()) throw ConfigError("task.name: an external task needs a name of its own");
  if (name.find('@') != std::string::npos)
    throw ConfigError("task.name '" + name + "': '@' separates a task's name from its version; give the version in "
                      "task.external.version");
  if (const TaskRow* row = lookup_task(name))
    throw ConfigError("task.external: '" + name + "' is " +
                      (row->family == TaskFamily::kPlugin ? "a loaded plugin's task" : "a built-in task") +
                      "; an external task needs a name of its own");
  if (config.has_arm() || config.has_robot() || config.has_function() || config.has_plugin())
    throw ConfigError("task.external: the task's other options (task.arm, .robot, .function, .plugin) belong to "
                      "tasks qdfleet evaluates itself; set only task.external");
  const config::ExternalTask& t = config.external();
  if (t.version().empty() || t.version().find('@') != std::string::npos)
    throw ConfigError("task.external.version: must be non-empty and without '@'");
  if (t.genotype_dim() <= 0 || t.genotype_dim() > (1 << 24))
    throw ConfigError("task.external.genotype_dim: " + std::to_string(t.genotype_dim()) + " (must be in [1, 2^24])");
  const int n = t.genotype_dim();
  TaskSpec spec;
  spec.name = name;
  spec.genotype_dim = n;
  spec.genotype_lower = per_gene(t.genotype_lower(), n, -INFINITY, "task.external.genotype_lower");
  spec.genotype_upper = per_gene(t.genotype_upper(), n, INFINITY, "task.external.genotype_upper");
  if (t.init_lower().empty() != t.init_upper().empty())
    throw ConfigError("task.external: give both init_lower and init_upper, or neither");
  spec.init_lower = t.init_lower().empty() ? spec.genotype_lower
                                           : per_gene(t.init_lower(), n, 0, "task.external.init_lower");
  spec.init_upper = t.init_upper().empty() ? spec.genotype_upper
                                           : per_gene(t.init_upper(), n, 0, "task.external.init_upper");
  for (int j = 0; j < n; ++j) {
    const float lo = spec.genotype_lower[j], hi = spec.genotype_upper[j];
    const float init_lo = spec.init_lower[j], init_hi = spec.init_upper[j];
    if (std::isnan(lo) || std::isnan(hi) || !(lo < hi))
      throw ConfigError("task.external: genotype bounds [" + std::to_string(lo) + ", " + std::to_string(hi) +
                        "] of gene " + std::to_string(j) + " (lower < upper)");
    if (!std::isfinite(init_lo) || !std::isfinite(init_hi) || !(init_lo <= init_hi) || init_lo < lo || init_hi > hi ||
        !std::isfinite(init_hi - init_lo))
      throw ConfigError("task.external: initial range [" + std::to_string(init_lo) + ", " + std::to_string(init_hi) +
                        "] of gene " + std::to_string(j) +
                        " (finite, within the genotype bounds; give init_lower and init_upper when the genotype "
                        "is unbounded)");
  }
  const int d = t.descriptor_lower_size();
  if (d == 0 || t.descriptor_upper_size() != d)
    throw ConfigError("task.external: descriptor_lower and descriptor_upper need one value a descriptor dimension "
                      "each (" + std::to_string(d) + " and " + std::to_string(t.descriptor_upper_size()) + " given)");
  for (int k = 0; k < d; ++k)
    if (!std::isfinite(t.descriptor_lower(k)) || !std::isfinite(t.descriptor_upper(k)) ||
        !(t.descriptor_lower(k) < t.descriptor_upper(k)) || !std::isfinite(t.descriptor_upper(k) - t.descriptor_lower(k)))
      throw ConfigError("task.external: descriptor bounds [" + std::to_string(t.descriptor_lower(k)) + ", " +
                        std::to_string(t.descriptor_upper(k)) + "] in dimension " + std::to_string(k) +
                        " (finite, lower < upper)");
  spec.descriptor_dim = d;
  spec.descriptor_lower = Eigen::Map<const Eigen::VectorXd>(t.descriptor_lower().data(), d);
  spec.descriptor_upper = Eigen::Map<const Eigen::VectorXd>(t.descriptor_upper().data(), d);
  if (t.episode_length() < 0)
    throw ConfigError("task.external.episode_length: " + std::to_string(t.episode_length()) + " (must be >= 0)");
  spec.episode_length = t.episode_length();
  return spec;
}

}  // namespace qdfleet
