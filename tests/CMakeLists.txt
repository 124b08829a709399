# Tests mirror the source tree: tests/<folder>/ holds the tests of the library of that name
# (tests/emitters/ of master/emitters/, tests/physics/ of worker/physics/, ...);
# tests/integration/ starts the real programs.
find_package(GTest REQUIRED)
include(GoogleTest)

# qdfleet_add_test(SOURCE LIBS...): one GoogleTest binary named after SOURCE, registered
# with ctest under the label "unit".
function(qdfleet_add_test source)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE QD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit)
endfunction()

qdfleet_add_test(common/rng_test.cc qdfleet_common)
qdfleet_add_test(wire/wire_guard_test.cc qdfleet_wire)
qdfleet_add_test(archive/archive_test.cc qdfleet_archive)
qdfleet_add_test(archive/cell_locator_test.cc qdfleet_archive)
qdfleet_add_test(archive/metrics_test.cc qdfleet_archive)
qdfleet_add_test(emitters/isoline_test.cc qdfleet_emitters)
qdfleet_add_test(emitters/es_optimizer_test.cc qdfleet_emitters)
qdfleet_add_test(emitters/novelty_archive_test.cc qdfleet_emitters)
qdfleet_add_test(emitters/es_emitters_test.cc qdfleet_run qdfleet_worker)
qdfleet_add_test(run/experiment_config_test.cc qdfleet_run)
qdfleet_add_test(run/scheduler_test.cc qdfleet_run)
qdfleet_add_test(run/experiment_test.cc qdfleet_run qdfleet_worker)
qdfleet_add_test(run/hostile_input_test.cc qdfleet_run qdfleet_worker)
qdfleet_add_test(run/reevaluation_test.cc qdfleet_run qdfleet_worker)
qdfleet_add_test(evaluators/arm_evaluator_test.cc qdfleet_evaluators)

add_subdirectory(integration)
add_subdirectory(physics)
add_subdirectory(tools)

if(QDFLEET_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(qd-bench-master bench/master_bench.cc)
  target_link_libraries(qd-bench-master PRIVATE qdfleet_emitters benchmark::benchmark benchmark::benchmark_main)
endif()
