# The worker side: Bullet physics (physics/), the evaluators of every task (evaluators/),
# and the worker process that serves work units with a thread pool.
add_subdirectory(physics)
add_subdirectory(evaluators)

add_library(qdfleet_worker STATIC
  worker.cc
  evaluation_handler.cc
  variation_handler.cc
  training_handler.cc
  parent_handler.cc
  master_watch.cc
  reply_buses.cc
  unit_watchdog.cc
  learner_replica.cc
  parent_cache.cc
  agent_host.cc
  worker_program.cc
)
# Nothing here includes master/: what both sides run is under common/ (PBT's agents,
# common/learning/agent.h, among it).
target_link_libraries(qdfleet_worker PUBLIC qdfleet_evaluators qdfleet_wire qdfleet_tasks qdfleet_learning)

add_executable(qd-worker qd_worker_main.cc)
target_link_libraries(qd-worker PRIVATE qdfleet_worker)
install(TARGETS qd-worker RUNTIME DESTINATION bin)
