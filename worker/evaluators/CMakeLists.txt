# The scoring function of every task: (genotypes, episode seeds) -> (fitness, descriptors,
# validity), one instance per worker thread.
add_library(qdfleet_evaluators STATIC
  evaluator_registry.cc
  arm_evaluator.cc
  function_evaluator.cc
  robot_evaluator.cc
  null_evaluator.cc
  plugin_evaluator.cc
  external_evaluator.cc
)
target_link_libraries(qdfleet_evaluators PUBLIC qdfleet_tasks qdfleet_physics)
