add_library(qdfleet_worker STATIC
  arm_evaluator.cc
  evaluator_registry.cc
  worker.cc
)
target_include_directories(qdfleet_worker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qdfleet_worker PUBLIC qdfleet_common)
# Bullet physics tasks (robots built in code), linked into every worker.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/physics/CMakeLists.txt)
  add_subdirectory(physics)
  target_link_libraries(qdfleet_worker PUBLIC qdfleet_physics)
endif()

add_executable(qd-worker worker_main.cc)
target_link_libraries(qd-worker PRIVATE qdfleet_worker)

install(TARGETS qd-worker RUNTIME DESTINATION bin)
