# What master and workers both know of a task: its spec (shapes, bounds, offset), the robot
# task table and the policy network layout.
add_library(qdfleet_tasks STATIC
  task_spec.cc
  task_table.cc
  arm_task.cc
  function_tasks.cc
  robot_tasks.cc
  policy_mlp.cc
)
target_link_libraries(qdfleet_tasks PUBLIC qdfleet_common qdfleet_proto)
