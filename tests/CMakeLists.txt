# Tests mirror the source tree: tests/<folder>/ holds the tests of the library of that name
# (tests/emitters/ of master/emitters/, tests/physics/ of worker/physics/, ...);
# tests/integration/ starts the real programs.
find_package(GTest REQUIRED)
include(GoogleTest)

# Time-outs are safety nets, never verdicts: a sanitized build runs 2-10x slower, so every
# TIMEOUT below and the scripts' own waits (QD_TIME_SCALE, tests/integration/lib.sh) are
# scaled for the build.
if(QDFLEET_TSAN)
  set(QDFLEET_TIME_SCALE 6)
elseif(QDFLEET_SANITIZE)
  set(QDFLEET_TIME_SCALE 4)
else()
  set(QDFLEET_TIME_SCALE 1)
endif()
# qdfleet_timeout(VAR SECONDS): SECONDS (a Release build's safety net) for this build.
function(qdfleet_timeout var seconds)
  math(EXPR scaled "${seconds} * ${QDFLEET_TIME_SCALE}")
  set(${var} ${scaled} PARENT_SCOPE)
endfunction()
qdfleet_timeout(QDFLEET_UNIT_TIMEOUT 300)

# What each pass of deploy/test.sh builds: test-pass-unit every unit test; test-pass-asan
# those and the programs its integration tests (label asan) start; test-pass-tsan the unit
# tests whose code starts threads (label unit_threads: a race needs two threads, and the
# other unit tests start none) and the programs of its integration tests (label tsan).
add_custom_target(test-pass-unit)
add_custom_target(test-pass-asan)
add_custom_target(test-pass-tsan)
add_dependencies(test-pass-asan test-pass-unit qd-master qd-worker qd-run qd-archive)
add_dependencies(test-pass-tsan qd-master qd-worker qd-run qd-archive)

# The check that keeps the label honest (thread_probe.cc): in a build without a sanitizer,
# a binary not labelled THREADS fails when one of its tests starts a thread.
if(NOT QDFLEET_SANITIZE AND NOT QDFLEET_TSAN)
  add_library(qdfleet_thread_probe OBJECT thread_probe.cc)
  target_link_libraries(qdfleet_thread_probe PRIVATE GTest::gtest ${CMAKE_DL_LIBS})
endif()

# qdfleet_add_test(SOURCE [THREADS] LIBS...): one GoogleTest binary named after SOURCE,
# registered with ctest under the label "unit", or "unit_threads" when its tests start threads.
function(qdfleet_add_test source)
  cmake_parse_arguments(PARSE_ARGV 1 arg "THREADS" "" "")
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE QD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${arg_UNPARSED_ARGUMENTS} GTest::gtest GTest::gtest_main)
  # One label (gtest_discover_tests cannot pass a list): unit_threads, which ctest's -L unit
  # (a regular expression) selects too.
  set(label unit)
  if(arg_THREADS)
    set(label unit_threads)
    add_dependencies(test-pass-tsan ${name})
  elseif(TARGET qdfleet_thread_probe)
    target_link_libraries(${name} PRIVATE qdfleet_thread_probe ${CMAKE_DL_LIBS})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES LABELS ${label} TIMEOUT ${QDFLEET_UNIT_TIMEOUT})
  add_dependencies(test-pass-unit ${name})
endfunction()

# The tree's rules (includes across master/ and worker/, file length): a script over the sources.
add_test(NAME source_rules COMMAND bash ${PROJECT_SOURCE_DIR}/tests/layout/source_rules_test.sh)
set_tests_properties(source_rules PROPERTIES LABELS unit TIMEOUT ${QDFLEET_UNIT_TIMEOUT})

# Protobuf messages of the tests (the toy emitter's config), generated as proto/ is.
set(TEST_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(TEST_PROTO tests/emitters/toy_emitter)
add_custom_command(
  OUTPUT ${TEST_PROTO_OUT}/${TEST_PROTO}.pb.cc ${TEST_PROTO_OUT}/${TEST_PROTO}.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TEST_PROTO_OUT}
  COMMAND protobuf::protoc --cpp_out=${TEST_PROTO_OUT} -I ${PROTO_SOURCE_ROOT} -I ${PROJECT_SOURCE_DIR}
          ${PROJECT_SOURCE_DIR}/${TEST_PROTO}.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/${TEST_PROTO}.proto ${CONFIG_PROTO}
  COMMENT "protoc ${TEST_PROTO}.proto")
add_library(qdfleet_test_proto STATIC ${TEST_PROTO_OUT}/${TEST_PROTO}.pb.cc)
target_include_directories(qdfleet_test_proto PUBLIC ${TEST_PROTO_OUT})
target_link_libraries(qdfleet_test_proto PUBLIC qdfleet_proto)
target_compile_options(qdfleet_test_proto PRIVATE -w)

qdfleet_add_test(common/rng_test.cc qdfleet_common)
qdfleet_add_test(common/durable_file_test.cc qdfleet_common)
qdfleet_add_test(wire/wire_guard_test.cc qdfleet_wire)
qdfleet_add_test(wire/work_unit_test.cc qdfleet_wire)
qdfleet_add_test(wire/message_auth_test.cc qdfleet_wire)
qdfleet_add_test(wire/fault_injection_test.cc qdfleet_wire)
qdfleet_add_test(wire/lcm_url_test.cc qdfleet_wire)
qdfleet_add_test(wire/local_delivery_test.cc THREADS qdfleet_wire)
qdfleet_add_test(wire/own_address_test.cc qdfleet_wire)
# UdpmSender's test opens udpm sockets: one ctest case, inside a private network namespace.
add_executable(udpm_sender_test wire/udpm_sender_test.cc)
target_include_directories(udpm_sender_test PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(udpm_sender_test PRIVATE qdfleet_wire GTest::gtest GTest::gtest_main)
if(QDFLEET_SANITIZE)
  # It subscribes with LCM's C++ API, whose header trips UBSan's vptr check (common/wire/CMakeLists.txt).
  target_compile_options(udpm_sender_test PRIVATE -fno-sanitize=vptr)
endif()
add_test(NAME UdpmSender COMMAND bash ${PROJECT_SOURCE_DIR}/tests/integration/in_netns.sh
         $<TARGET_FILE:udpm_sender_test>)
set_tests_properties(UdpmSender PROPERTIES LABELS unit_threads TIMEOUT ${QDFLEET_UNIT_TIMEOUT} SKIP_RETURN_CODE 77)
add_dependencies(test-pass-unit udpm_sender_test)
add_dependencies(test-pass-tsan udpm_sender_test)
qdfleet_add_test(archive/archive_test.cc qdfleet_archive)
qdfleet_add_test(archive/cell_locator_test.cc THREADS qdfleet_archive)
qdfleet_add_test(archive/cvt_cache_test.cc qdfleet_archive)
qdfleet_add_test(archive/plane_index_test.cc qdfleet_archive)
qdfleet_add_test(archive/metrics_test.cc qdfleet_archive)
qdfleet_add_test(archive/candidate_batch_test.cc qdfleet_archive)
qdfleet_add_test(archive/parent_references_test.cc qdfleet_emitters qdfleet_wire)
# tests/emitters/: every *_test.cc, registered by name. One links the libraries of its
# fixture (emitter_fixture.h: the experiment and the evaluators, neither the run loop nor
# the worker); a file that needs other arguments of qdfleet_add_test says so
# in a line of its own, e.g. "// ctest: THREADS qdfleet_run qdfleet_worker" when its tests
# start threads (the thread probe fails it otherwise).
file(GLOB EMITTER_TESTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} emitters/*_test.cc)
foreach(test ${EMITTER_TESTS})
  file(STRINGS ${test} ctest_line REGEX "^// ctest: " LIMIT_COUNT 1)
  if(ctest_line)
    string(REGEX REPLACE "^// ctest: " "" test_args "${ctest_line}")
    separate_arguments(test_args)
  else()
    set(test_args qdfleet_experiment qdfleet_evaluators)
  endif()
  qdfleet_add_test(${test} ${test_args})
endforeach()
qdfleet_add_test(run/experiment_config_test.cc qdfleet_run)
qdfleet_add_test(run/scheduler_test.cc qdfleet_run)
qdfleet_add_test(run/fleet_routes_test.cc qdfleet_run)
qdfleet_add_test(run/parent_announcer_test.cc qdfleet_run)
qdfleet_add_test(run/trajectory_assembly_test.cc qdfleet_run)
qdfleet_add_test(run/experiment_test.cc THREADS qdfleet_run qdfleet_worker)
qdfleet_add_test(run/hostile_input_test.cc THREADS qdfleet_run qdfleet_worker)
qdfleet_add_test(run/reevaluation_test.cc THREADS qdfleet_run qdfleet_worker)
qdfleet_add_test(run/checkpoint_test.cc THREADS qdfleet_run qdfleet_worker)
qdfleet_add_test(run/memory_estimate_test.cc qdfleet_run)
qdfleet_add_test(run/es_over_the_wire_test.cc THREADS qdfleet_run qdfleet_worker)
qdfleet_add_test(tasks/task_table_test.cc qdfleet_tasks)
qdfleet_add_test(tasks/function_tasks_test.cc qdfleet_tasks qdfleet_evaluators)
# Task plugins: the example and the misbehaving test plugins, loaded from the build tree.
add_subdirectory(plugins)
qdfleet_add_test(tasks/task_plugin_test.cc qdfleet_evaluators)
add_dependencies(task_plugin_test example_rastrigin_task faulty_task faulty_task_other_abi faulty_task_named_arm
                 faulty_task_no_entry)
target_compile_definitions(task_plugin_test PRIVATE QD_BINARY_DIR="${PROJECT_BINARY_DIR}")
qdfleet_add_test(tasks/external_task_test.cc qdfleet_evaluators)
# The Python SDK in one process (tests/python/test_sdk.py), one test a class.
if(QDFLEET_PYTHON)
  foreach(suite Run Checkpoints)
    add_test(NAME python_sdk.${suite} COMMAND ${Python3_EXECUTABLE} -m unittest -v test_sdk.${suite})
    set_tests_properties(python_sdk.${suite} PROPERTIES LABELS "unit;python" TIMEOUT 120 ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}/python;QD_ARCHIVE=$<TARGET_FILE:qd-archive>")
  endforeach()
  # The example of the README, in a scratch directory.
  add_test(NAME python_example COMMAND bash -c "d=$(mktemp -d) && trap 'rm -rf $d' EXIT && ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/deploy/examples/python/rastrigin.py $d/out")
  add_dependencies(test-pass-unit _qdfleet qd-archive)
  set_tests_properties(python_example PROPERTIES LABELS "integration;python" TIMEOUT 120
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python")
endif()
qdfleet_add_test(learning/mlp_test.cc qdfleet_learning qdfleet_tasks)
qdfleet_add_test(learning/replay_buffer_test.cc qdfleet_learning)
qdfleet_add_test(learning/td3_test.cc qdfleet_learning)
qdfleet_add_test(learning/sac_test.cc qdfleet_learning)
qdfleet_add_test(worker/learner_replica_test.cc THREADS qdfleet_worker qdfleet_learning)
qdfleet_add_test(worker/worker_test.cc THREADS qdfleet_worker qdfleet_archive)
qdfleet_add_test(worker/parent_cache_test.cc qdfleet_worker)
qdfleet_add_test(worker/agent_host_test.cc qdfleet_worker qdfleet_learning)
qdfleet_add_test(evaluators/arm_evaluator_test.cc qdfleet_evaluators)
qdfleet_add_test(evaluators/evaluator_registry_test.cc qdfleet_evaluators)
qdfleet_add_test(evaluators/cuda_kernel_math_test.cc qdfleet_evaluators)
# Needs a CUDA device: not in the suite (a skipped test proves nothing), run by
# deploy/gpu-check.sh, which says why each one skips where no device is usable.
add_executable(cuda_evaluator_test evaluators/cuda_evaluator_test.cc)
target_include_directories(cuda_evaluator_test PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(cuda_evaluator_test PRIVATE qdfleet_evaluators GTest::gtest GTest::gtest_main)
gtest_discover_tests(cuda_evaluator_test DISCOVERY_TIMEOUT 30 PROPERTIES LABELS gpu)

add_subdirectory(integration)
add_subdirectory(physics)
add_subdirectory(tools)

if(QDFLEET_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(qd-bench-master bench/master_bench.cc)
  target_link_libraries(qd-bench-master PRIVATE qdfleet_emitters benchmark::benchmark benchmark::benchmark_main)
  add_executable(qd-bench-checkpoint bench/checkpoint_bench.cc)
  target_link_libraries(qd-bench-checkpoint PRIVATE qdfleet_run benchmark::benchmark benchmark::benchmark_main)
  add_executable(qd-bench-learner bench/learner_bench.cc)
  target_link_libraries(qd-bench-learner PRIVATE qdfleet_learning qdfleet_emitters benchmark::benchmark benchmark::benchmark_main)
  # The plugin path's overhead over a plugin's own evaluate().
  add_executable(qd-bench-plugin bench/plugin_bench.cc)
  target_compile_definitions(qd-bench-plugin PRIVATE QD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_link_libraries(qd-bench-plugin PRIVATE qdfleet_evaluators benchmark::benchmark benchmark::benchmark_main)
  add_dependencies(qd-bench-plugin example_rastrigin_task)
endif()
