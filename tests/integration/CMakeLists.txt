# Command-line behaviour and processes talking over LCM. The network tests create their own
# private network namespace (loopback only) and need root or unprivileged user namespaces.

# The rogue publisher of the fault suite.
add_executable(qd-inject qd_inject_main.cc)
target_link_libraries(qd-inject PRIVATE qdfleet_wire qdfleet_proto)

set(QD_BIN_ENV "QD_MASTER=$<TARGET_FILE:qd-master>;QD_WORKER=$<TARGET_FILE:qd-worker>;QD_RUN=$<TARGET_FILE:qd-run>;QD_ARCHIVE=$<TARGET_FILE:qd-archive>;QD_INJECT=$<TARGET_FILE:qd-inject>;QD_SOURCE_DIR=${PROJECT_SOURCE_DIR};QD_PROTO_ROOT=${PROTO_SOURCE_ROOT}")
# The example task plugin and the test plugins (tests/plugins/).
list(APPEND QD_BIN_ENV "QD_EXAMPLE_PLUGIN=$<TARGET_FILE:example_rastrigin_task>"
     "QD_FAULTY_PLUGIN=$<TARGET_FILE:faulty_task>" "QD_FAULTY_PLUGIN_V2=$<TARGET_FILE:faulty_task_v2>"
     "QD_PLUGIN_DIR=${PROJECT_BINARY_DIR}/test_plugins")
list(APPEND QD_BIN_ENV "QD_TIME_SCALE=${QDFLEET_TIME_SCALE}")

# The integration tests the sanitizer passes run besides the unit tests (deploy/test.sh):
# label asan for what exercises the wire, parsing, resume and the processes' threads, label
# tsan for the fleets whose processes run thread pools. The Release pass runs them all.
set(QDFLEET_ASAN_TESTS cli_errors embedded_run udpm_fleet reevaluate_udpm
    faults_rogue faults_rogue_hmac faults_refs_rogue faults_refs_rogue_hmac faults_duplicate_reorder
    faults_loss30 faults_refs_loss30 faults_kill_one_worker faults_kill_master faults_refs_kill_master
    faults_cma_me_kill_master faults_pga_me_workers_loss10 faults_pbt_me_workers_loss10
    plugin_fleet_crash plugin_fleet_error
    operator_checkpoints operator_stop_continue operator_interrupted_master operator_fleet_wrong_key
    operator_fleet_two_masters disk_full_brief disk_full_sigterm)
set(QDFLEET_TSAN_TESTS embedded_run udpm_fleet faults_kill_one_worker faults_pbt_me_workers_loss10)
add_dependencies(test-pass-asan qd-inject faulty_task faulty_task_v2 example_rastrigin_task)
add_dependencies(test-pass-tsan qd-inject)

# qdfleet_script_test(NAME TIMEOUT LABELS COMMAND...): a script test with the programs'
# environment; TIMEOUT is a Release build's safety net (scaled for sanitized builds), exit 77
# is a skip, and the pass labels come from the lists above.
function(qdfleet_script_test name timeout labels)
  add_test(NAME ${name} COMMAND ${ARGN})
  if(name IN_LIST QDFLEET_ASAN_TESTS)
    list(APPEND labels asan)
  endif()
  if(name IN_LIST QDFLEET_TSAN_TESTS)
    list(APPEND labels tsan)
  endif()
  qdfleet_timeout(scaled ${timeout})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT ${scaled}
                       LABELS "${labels}" SKIP_RETURN_CODE 77)
endfunction()

set(script_dir ${CMAKE_CURRENT_SOURCE_DIR})
qdfleet_script_test(cli_errors 120 integration bash ${script_dir}/cli_errors.sh)
qdfleet_script_test(embedded_run 120 integration bash ${script_dir}/embedded_run.sh)
qdfleet_script_test(udpm_fleet 300 integration bash ${script_dir}/udpm_fleet.sh)
qdfleet_script_test(physics_fleet 240 integration bash ${script_dir}/physics_fleet.sh)

foreach(case kill_one_worker kill_all_workers stop_worker loss10 loss30 duplicate_reorder
             kill_master rogue rogue_hmac join_midrun
             pga_me_kill_one_worker pga_me_loss10 pga_me_kill_master
             qd_pg_kill_one_worker qd_pg_loss10
             pga_me_workers_kill_one_worker pga_me_workers_loss10 pga_me_workers_kill_master
             qd_pg_workers_loss10
             pbt_me_kill_one_worker pbt_me_kill_master
             pbt_me_workers_kill_one_worker pbt_me_workers_loss10 pbt_me_workers_kill_master
             pbt_me_workers_interrupt_master
             cma_me_kill_one_worker cma_me_kill_master
             refs_loss30 refs_kill_master refs_join_midrun refs_rogue refs_rogue_hmac)
  qdfleet_script_test(faults_${case} 300 "integration;faults" bash ${script_dir}/faults.sh ${case})
endforeach()

# Task plugins loaded by the master and the workers (plugin_fleet.sh lists the cases).
foreach(case fleet wrong_worker crash hang error stop_hung)
  qdfleet_script_test(plugin_fleet_${case} 120 "integration;faults" bash ${script_dir}/plugin_fleet.sh ${case})
endforeach()

# Python tasks served by Python worker processes (python_fleet.sh lists the cases).
if(QDFLEET_PYTHON)
  list(APPEND QD_BIN_ENV "QD_PYTHON=${Python3_EXECUTABLE}" "QD_PYTHON_PATH=${PROJECT_BINARY_DIR}/python")
  foreach(case fleet raising errors)
    qdfleet_script_test(python_fleet_${case} 120 "integration;python" bash ${script_dir}/python_fleet.sh ${case})
  endforeach()
endif()

# Corrected metrics (--reevaluate): qd-run, and qd-master with qd-worker processes over udpm.
foreach(case embedded udpm)
  qdfleet_script_test(reevaluate_${case} 120 integration bash ${script_dir}/reevaluate.sh ${case})
endforeach()

# Operator mistakes: re-runs, stops, locks, damaged checkpoints, misconfigured fleets.
foreach(case rerun stop_continue lock checkpoints interrupted_master fleet_wrong_key
             fleet_keyless_master fleet_other_prefix fleet_duplicate_id fleet_two_masters)
  qdfleet_script_test(operator_${case} 120 integration bash ${script_dir}/operator.sh ${case})
endforeach()

# A disk that fills up (briefly, for good, under SIGTERM) or is read-only, on a small tmpfs
# in a private mount namespace.
foreach(case brief persistent sigterm read_only)
  qdfleet_script_test(disk_full_${case} 180 integration bash ${script_dir}/disk_full.sh ${case})
endforeach()

# qd-run against MAP-Elites written from its definitions (tests/golden/map_elites_arm.py).
qdfleet_script_test(golden_map_elites 120 integration bash ${PROJECT_SOURCE_DIR}/tests/golden/golden.sh)
