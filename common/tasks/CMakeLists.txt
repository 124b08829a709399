# What master and workers both know of a task: its spec (shapes, bounds, offset), the robot
# task table, the policy network layout, the loader of task plugins and the shape of
# external tasks.
add_library(qdfleet_tasks STATIC
  task_spec.cc
  task_table.cc
  arm_task.cc
  function_tasks.cc
  robot_tasks.cc
  policy_mlp.cc
  task_plugin.cc
  external_task.cc
)
target_link_libraries(qdfleet_tasks PUBLIC qdfleet_common qdfleet_proto PRIVATE ${CMAKE_DL_LIBS})
