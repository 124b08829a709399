#include "common/tasks/task_table.h"

#include <deque>
#include <mutex>

#include "common/config_error.h"
#include "common/tasks/arm_task.h"
#include "common/tasks/function_tasks.h"
#include "common/tasks/robot_tasks.h"

namespace qdfleet {

namespace {

std::vector<TaskRow> make_table() {
  std::vector<TaskRow> rows = {{"arm", TaskFamily::kArm, arm_task_spec}};
  for (const RobotTaskInfo& t : robot_tasks()) rows.push_back({t.name, TaskFamily::kRobot, robot_task_spec});
  for (const FunctionTaskInfo& t : function_tasks())
    rows.push_back({t.name, TaskFamily::kFunction, function_task_spec});
  return rows;
}

const std::vector<TaskRow>& built_in_rows() {
  static const std::vector<TaskRow> rows = make_table();
  return rows;
}

// Plugin rows are added at start-up and read by every evaluation thread; a deque keeps the
// references find_task hands out valid as rows are added.
struct PluginRows {
  std::mutex mutex;
  std::deque<TaskRow> rows;
};

PluginRows& plugin_rows() {
  static PluginRows rows;
  return rows;
}

}  // namespace

std::vector<TaskRow> task_table() {
  std::vector<TaskRow> rows = built_in_rows();
  PluginRows& plugins = plugin_rows();
  std::lock_guard<std::mutex> lock(plugins.mutex);
  rows.insert(rows.end(), plugins.rows.begin(), plugins.rows.end());
  return rows;
}

const TaskRow* lookup_task(const std::string& name) {
  for (const TaskRow& row : built_in_rows())
    if (row.name == name) return &row;
  PluginRows& plugins = plugin_rows();
  std::lock_guard<std::mutex> lock(plugins.mutex);
  for (const TaskRow& row : plugins.rows)
    if (row.name == name) return &row;
  return nullptr;
}

const TaskRow& find_task(const std::string& name) {
  if (const TaskRow* row = lookup_task(name)) return *row;
  std::string known;
  for (const TaskRow& row : task_table()) known += (known.empty() ? "" : ", ") + row.name;
  throw ConfigError("unknown task '" + name + "' (known: " + known +
                    "; a plugin's task is known once --plugin LIB loads it; a task evaluated "
                    "elsewhere, e.g. in Python, declares its shape in task.external)");
}

void add_plugin_task_row(TaskRow row) {
  const auto taken = [&](const char* as) {
    return ConfigError("task '" + row.name + "' exists already " + as + ": a plugin's task needs a name of its own");
  };
  for (const TaskRow& known : built_in_rows())
    if (known.name == row.name) throw taken("as a built-in task");
  PluginRows& plugins = plugin_rows();
  std::lock_guard<std::mutex> lock(plugins.mutex);
  for (const TaskRow& known : plugins.rows)
    if (known.name == row.name) throw taken("in another plugin");
  plugins.rows.push_back(std::move(row));
}

std::string task_key(const TaskRow& row) {
  return row.version.empty() ? row.name : row.name + "@" + row.version;
}

std::string task_key(const config::TaskConfig& config) {
  if (config.has_external()) return config.name() + "@" + config.external().version();
  return task_key(find_task(config.name()));
}

}  // namespace qdfleet
