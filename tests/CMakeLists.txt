find_package(GTest REQUIRED)
include(GoogleTest)

# qdfleet_add_test(NAME SOURCE LIBS...): one GoogleTest binary, registered with ctest.
function(qdfleet_add_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit)
endfunction()

qdfleet_add_test(rng_test rng_test.cc qdfleet_common)
qdfleet_add_test(cell_locator_test cell_locator_test.cc qdfleet_master)
qdfleet_add_test(archive_test archive_test.cc qdfleet_master)
qdfleet_add_test(metrics_test metrics_test.cc qdfleet_master)
qdfleet_add_test(isoline_test isoline_test.cc qdfleet_master)
qdfleet_add_test(arm_test arm_test.cc qdfleet_worker)
qdfleet_add_test(config_test config_test.cc qdfleet_master)
qdfleet_add_test(scheduler_test scheduler_test.cc qdfleet_master)
qdfleet_add_test(experiment_test experiment_test.cc qdfleet_master qdfleet_worker)
qdfleet_add_test(hostile_input_test hostile_input_test.cc qdfleet_master qdfleet_worker)
qdfleet_add_test(wire_guard_test wire_guard_test.cc qdfleet_common)
qdfleet_add_test(es_test es_test.cc qdfleet_master)
qdfleet_add_test(novelty_test novelty_test.cc qdfleet_master)
qdfleet_add_test(reevaluation_test reevaluation_test.cc qdfleet_master qdfleet_worker)
qdfleet_add_test(es_emitters_test es_emitters_test.cc qdfleet_master qdfleet_worker)
target_compile_definitions(wire_guard_test PRIVATE QD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(qd-inject tools/inject_main.cc)
target_link_libraries(qd-inject PRIVATE qdfleet_common)

# Command-line behaviour and processes talking over LCM. The network tests create their own
# private network namespace (loopback only) and need root or unprivileged user namespaces.
set(QD_BIN_ENV "QD_MASTER=$<TARGET_FILE:qd-master>;QD_WORKER=$<TARGET_FILE:qd-worker>;QD_RUN=$<TARGET_FILE:qd-run>;QD_ARCHIVE=$<TARGET_FILE:qd-archive>;QD_INJECT=$<TARGET_FILE:qd-inject>;QD_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
foreach(script cli_errors embedded_run udpm_fleet physics_fleet)
  add_test(NAME ${script} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/${script}.sh)
  set_tests_properties(${script} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300 LABELS integration SKIP_RETURN_CODE 77)
endforeach()

foreach(case kill_one_worker kill_all_workers stop_worker loss10 loss30 duplicate_reorder
             kill_master rogue rogue_hmac join_midrun)
  add_test(NAME faults_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/faults.sh ${case})
  set_tests_properties(faults_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS "integration;faults" SKIP_RETURN_CODE 77)
endforeach()

# Corrected metrics (--reevaluate): qd-run, and qd-master with qd-worker processes over udpm.
foreach(case embedded udpm)
  add_test(NAME reevaluate_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/reevaluate.sh ${case})
  set_tests_properties(reevaluate_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS integration SKIP_RETURN_CODE 77)
endforeach()

# Physics tasks and operator tools keep their tests in their own folders.
foreach(sub physics tools_tests)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()

if(QDFLEET_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(qd-bench-master bench/master_bench.cc)
  target_link_libraries(qd-bench-master PRIVATE qdfleet_master benchmark::benchmark benchmark::benchmark_main)
endif()
target_compile_definitions(config_test PRIVATE QD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
