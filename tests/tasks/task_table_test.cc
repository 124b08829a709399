#include <gtest/gtest.h>

#include <set>

#include "common/config_error.h"
#include "common/tasks/function_tasks.h"
#include "common/tasks/robot_tasks.h"
#include "common/tasks/task_table.h"

namespace qdfleet {
namespace {

TEST(TaskTable, HoldsTheArmEveryRobotTaskAndEveryFunctionOnceInTheirOrder) {
  const std::vector<TaskRow>& rows = task_table();
  ASSERT_EQ(rows.size(), 1 + robot_tasks().size() + function_tasks().size());
  EXPECT_EQ(rows[0].name, "arm");
  EXPECT_EQ(rows[0].family, TaskFamily::kArm);
  for (size_t i = 0; i < robot_tasks().size(); ++i) {
    EXPECT_EQ(rows[i + 1].name, robot_tasks()[i].name);
    EXPECT_EQ(rows[i + 1].family, TaskFamily::kRobot);
  }
  for (size_t i = 0; i < function_tasks().size(); ++i) {
    EXPECT_EQ(rows[i + 1 + robot_tasks().size()].name, function_tasks()[i].name);
    EXPECT_EQ(rows[i + 1 + robot_tasks().size()].family, TaskFamily::kFunction);
  }
  std::set<std::string> names;
  for (const TaskRow& row : rows) EXPECT_TRUE(names.insert(row.name).second) << row.name;
}

TEST(TaskTable, EveryRowBuildsTheSpecOfItsOwnName) {
  for (const TaskRow& row : task_table()) {
    config::TaskConfig c;
    c.set_name(row.name);
    const TaskSpec spec = make_task_spec(c);
    EXPECT_EQ(spec.name, row.name);
    EXPECT_GT(spec.genotype_dim, 0) << row.name;
    EXPECT_GT(spec.descriptor_dim, 0) << row.name;
    EXPECT_TRUE((spec.descriptor_lower.array() < spec.descriptor_upper.array()).all()) << row.name;
  }
}

TEST(TaskTable, UnknownTaskIsAConfigErrorNamingTheKnownOnes) {
  try {
    find_task("no_such_task");
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'no_such_task'"), std::string::npos) << what;
    for (const TaskRow& row : task_table()) EXPECT_NE(what.find(row.name), std::string::npos) << what;
  }
  config::TaskConfig c;
  c.set_name("no_such_task");
  EXPECT_THROW(make_task_spec(c), ConfigError);
}

TEST(TaskTable, ArmSpecShapesAndOffset) {
  config::TaskConfig t;
  t.mutable_arm()->set_dof(7);
  const TaskSpec s = make_task_spec(t);
  EXPECT_EQ(s.genotype_dim, 7);
  EXPECT_EQ(s.descriptor_dim, 2);
  EXPECT_EQ(s.qd_offset, 1.0);
  t.set_qd_offset(0.5);
  EXPECT_EQ(make_task_spec(t).qd_offset, 0.5);
  t.mutable_arm()->set_dof(0);
  EXPECT_THROW(make_task_spec(t), ConfigError);
}

TEST(TaskTable, OptionsOfAnotherTaskFamilyAreRefusedByName) {
  config::TaskConfig arm;
  arm.mutable_robot()->add_hidden_sizes(64);
  try {
    make_task_spec(arm);
    FAIL() << "robot options accepted on the arm";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("task.robot"), std::string::npos) << e.what();
  }
  config::TaskConfig ant;
  ant.set_name("ant_uni");
  ant.mutable_arm()->set_dof(10);
  try {
    make_task_spec(ant);
    FAIL() << "arm options accepted on ant_uni";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("task.arm"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace qdfleet
