#include "common/tasks/task_table.h"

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

}  // namespace

const std::vector<TaskRow>& task_table() {
  static const std::vector<TaskRow> rows = make_table();
  return rows;
}

const TaskRow& find_task(const std::string& name) {
  for (const TaskRow& row : task_table())
    if (row.name == name) return row;
  std::string known;
  for (const TaskRow& row : task_table()) known += (known.empty() ? "" : ", ") + row.name;
  throw ConfigError("unknown task '" + name + "' (known: " + known + ")");
}

}  // namespace qdfleet
