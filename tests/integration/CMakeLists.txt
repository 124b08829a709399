# Command-line behaviour and processes talking over LCM. The network tests create their own
# private network namespace (loopback only) and need root or unprivileged user namespaces.

# The rogue publisher of the fault suite.
add_executable(qd-inject qd_inject_main.cc)
target_link_libraries(qd-inject PRIVATE qdfleet_wire qdfleet_proto)

set(QD_BIN_ENV "QD_MASTER=$<TARGET_FILE:qd-master>;QD_WORKER=$<TARGET_FILE:qd-worker>;QD_RUN=$<TARGET_FILE:qd-run>;QD_ARCHIVE=$<TARGET_FILE:qd-archive>;QD_INJECT=$<TARGET_FILE:qd-inject>;QD_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# The example task plugin and the test plugins (tests/plugins/).
list(APPEND QD_BIN_ENV "QD_EXAMPLE_PLUGIN=$<TARGET_FILE:example_rastrigin_task>"
     "QD_FAULTY_PLUGIN=$<TARGET_FILE:faulty_task>" "QD_FAULTY_PLUGIN_V2=$<TARGET_FILE:faulty_task_v2>"
     "QD_PLUGIN_DIR=${PROJECT_BINARY_DIR}/test_plugins")
foreach(script cli_errors embedded_run udpm_fleet physics_fleet)
  add_test(NAME ${script} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${script}.sh)
  set_tests_properties(${script} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300 LABELS integration SKIP_RETURN_CODE 77)
endforeach()
# The ThreadSanitizer pass of deploy/test.sh runs the unit tests and this fleet (worker
# processes with thread pools, the master's io thread).
set_tests_properties(udpm_fleet PROPERTIES LABELS "integration;tsan")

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
  add_test(NAME faults_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults.sh ${case})
  set_tests_properties(faults_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS "integration;faults" SKIP_RETURN_CODE 77)
endforeach()

# Task plugins loaded by the master and the workers (plugin_fleet.sh lists the cases).
foreach(case fleet wrong_worker crash hang error stop_hung)
  add_test(NAME plugin_fleet_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/plugin_fleet.sh ${case})
  set_tests_properties(plugin_fleet_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS "integration;faults" SKIP_RETURN_CODE 77)
endforeach()

# Python tasks served by Python worker processes (python_fleet.sh lists the cases).
if(QDFLEET_PYTHON)
  foreach(case fleet raising errors)
    add_test(NAME python_fleet_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python_fleet.sh ${case})
    set_tests_properties(python_fleet_${case} PROPERTIES ENVIRONMENT
                         "${QD_BIN_ENV};QD_PYTHON=${Python3_EXECUTABLE};QD_PYTHON_PATH=${PROJECT_BINARY_DIR}/python"
                         TIMEOUT 300 LABELS "integration;python" SKIP_RETURN_CODE 77)
  endforeach()
endif()

# Corrected metrics (--reevaluate): qd-run, and qd-master with qd-worker processes over udpm.
foreach(case embedded udpm)
  add_test(NAME reevaluate_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reevaluate.sh ${case})
  set_tests_properties(reevaluate_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS integration SKIP_RETURN_CODE 77)
endforeach()

# Operator mistakes: re-runs, stops, locks, damaged checkpoints, misconfigured fleets.
foreach(case rerun stop_continue lock checkpoints interrupted_master fleet_wrong_key
             fleet_keyless_master fleet_other_prefix fleet_duplicate_id fleet_two_masters)
  add_test(NAME operator_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/operator.sh ${case})
  set_tests_properties(operator_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS integration SKIP_RETURN_CODE 77)
endforeach()

# A disk that fills up (briefly, for good, under SIGTERM) or is read-only, on a small tmpfs
# in a private mount namespace.
foreach(case brief persistent sigterm read_only)
  add_test(NAME disk_full_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/disk_full.sh ${case})
  set_tests_properties(disk_full_${case} PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                       LABELS integration SKIP_RETURN_CODE 77)
endforeach()

# qd-run against MAP-Elites written from its definitions (tests/golden/map_elites_arm.py).
add_test(NAME golden_map_elites COMMAND bash ${PROJECT_SOURCE_DIR}/tests/golden/golden.sh)
set_tests_properties(golden_map_elites PROPERTIES ENVIRONMENT "${QD_BIN_ENV}" TIMEOUT 300
                     LABELS integration)
