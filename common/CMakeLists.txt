# What every program shares: the counter-based RNG and ES noise, the command line, progress
# output, allocator tuning and the error type. Includes name the path from the repository
# root ("common/rng.h"), for every target below it.
add_library(qdfleet_common STATIC
  rng.cc
  es_noise.cc
  cli.cc
  progress.cc
  memory_tuning.cc
)
target_include_directories(qdfleet_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(qdfleet_common PUBLIC Eigen3::Eigen)

add_subdirectory(wire)
add_subdirectory(tasks)
