# Bullet physics tasks: robots built in code as btMultiBody, one world per worker thread.
# Double precision throughout: the -float64 Bullet libraries (never mixed with the float
# ones) and BT_USE_DOUBLE_PRECISION, which the pkg-config target carries to every user.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)

add_library(qdfleet_physics STATIC
  robot_model.cc
  ant_model.cc
  walker2d_model.cc
  halfcheetah_model.cc
  hexapod_model.cc
  humanoid_model.cc
  joint_limit.cc
  world.cc
  episode.cc
)
target_link_libraries(qdfleet_physics PUBLIC qdfleet_tasks PkgConfig::BULLET)

# Throughput benchmark (a command, not a test): build/qd-bench-physics --help
add_executable(qd-bench-physics qd_bench_physics_main.cc)
target_link_libraries(qd-bench-physics PRIVATE qdfleet_physics Threads::Threads)
