add_library(qdfleet_common STATIC
  rng.cc
  task_spec.cc
  policy_mlp.cc
  robot_tasks.cc
  config.cc
  transport.cc
  cli.cc
  progress.cc
  message_auth.cc
  fault_injection.cc
  wire_guard.cc
  es_noise.cc
  memory_tuning.cc
)
target_include_directories(qdfleet_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(OpenSSL REQUIRED)
target_link_libraries(qdfleet_common PUBLIC qdfleet_proto qdfleet_wire Eigen3::Eigen Boost::boost Threads::Threads PRIVATE OpenSSL::Crypto)
