# What every program shares: the counter-based RNG, the command line, progress
# output, allocator tuning, the error types, durable files and SHA-256. Includes name the
# path from the repository root ("common/rng.h"), for every target below it. Nothing under
# common/ includes master/ or worker/: it is the code both sides reach.
add_library(qdfleet_common STATIC
  rng.cc
  cli.cc
  progress.cc
  memory_tuning.cc
  durable_file.cc
  sha256.cc
)
target_include_directories(qdfleet_common PUBLIC ${PROJECT_SOURCE_DIR})
find_package(OpenSSL REQUIRED)
target_link_libraries(qdfleet_common PUBLIC Eigen3::Eigen PRIVATE OpenSSL::Crypto)

add_subdirectory(variation)
add_subdirectory(wire)
add_subdirectory(learning)
add_subdirectory(tasks)

# The C API of task plugins (include/qdfleet/task.h): all a plugin needs from qdfleet.
add_library(qdfleet_task_api INTERFACE)
target_include_directories(qdfleet_task_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
install(FILES include/qdfleet/task.h DESTINATION include/qdfleet)
