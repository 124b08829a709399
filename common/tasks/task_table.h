// The one table of tasks. A task is one row: its name, its family (which worker code
// evaluates it) and how to build its spec from a config. The master's spec registry
// (make_task_spec) and the worker's evaluator registry (make_evaluator) both read this
// table, so no task can be known to one side and not to the other. The robot tasks add one
// row each from their own table (robot_tasks.h): a new robot task is one entry there. Task
// plugins (task_plugin.h) add a row each when a program loads them. An external task
// (external_task.h) has no row: its config declares its shape.
#pragma once

#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"

namespace qdfleet {

enum class TaskFamily {
  kArm,    // the planar arm (arm_task.h; worker/evaluators/arm_evaluator.h)
  kRobot,  // Bullet robots (robot_tasks.h; worker/evaluators/robot_evaluator.h)
  kFunction,  // benchmark functions (function_tasks.h; worker/evaluators/function_evaluator.h)
  kPlugin,    // a loaded task plugin (task_plugin.h; worker/evaluators/plugin_evaluator.h)
};

struct TaskRow {
  std::string name;
  TaskFamily family;
  // The master-side spec of the task. Throws ConfigError on bad parameters.
  TaskSpec (*spec)(const config::TaskConfig& config);
  // A plugin's version of its task; empty for a built-in task.
  std::string version = {};
};

// Every task: the arm, the robot tasks, the benchmark functions, each in their table's
// order, then the loaded plugins' in the order they were loaded.
std::vector<TaskRow> task_table();

// The row called `name`. Throws ConfigError naming the known tasks when there is none.
const TaskRow& find_task(const std::string& name);
// The row called `name`, or null.
const TaskRow* lookup_task(const std::string& name);

// Adds a plugin's row. Throws ConfigError when a task of that name exists.
void add_plugin_task_row(TaskRow row);

// What a worker announces for a task it serves and a master looks for: the name of a
// built-in task, "name@version" for a plugin's (two builds of a plugin may differ).
std::string task_key(const TaskRow& row);
// The key of a config's task: its row's, or "name@version" for an external task
// (task.external, external_task.h). Throws ConfigError for an unknown task.
std::string task_key(const config::TaskConfig& config);

}  // namespace qdfleet
