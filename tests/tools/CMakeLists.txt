# Tests of the operator tools: qd-archive (export, plots, curves), qd-log with lcm-logger and
# lcm-logplayer, qd-top, the Java wire types for lcm-spy, and a multi-host fleet on network
# namespaces joined by a bridge.

pkg_check_modules(QDT_CAIRO REQUIRED IMPORTED_TARGET cairo)

qdfleet_add_test(tools_test.cc qdfleet_plot qdfleet_tools PkgConfig::QDT_CAIRO)

# Helpers the scripts run.
add_executable(qd-wire-sample qd_wire_sample_main.cc)
target_link_libraries(qd-wire-sample PRIVATE qdfleet_wire qdfleet_proto)
add_executable(qd-archive-check qd_archive_check_main.cc)
target_link_libraries(qd-archive-check PRIVATE qdfleet_run)
add_executable(qd-png-probe qd_png_probe_main.cc)
target_link_libraries(qd-png-probe PRIVATE PkgConfig::QDT_CAIRO)

get_property(_wire_jar GLOBAL PROPERTY QDFLEET_WIRE_JAR)
get_property(_lcm_jar GLOBAL PROPERTY QDFLEET_LCM_JAR)
get_property(_javac GLOBAL PROPERTY QDFLEET_JAVAC)
get_property(_java GLOBAL PROPERTY QDFLEET_JAVA)
find_program(QDT_LCM_LOGGER lcm-logger)
find_program(QDT_LCM_LOGPLAYER lcm-logplayer)

set(QD_TOOLS_ENV
  "QD_MASTER=$<TARGET_FILE:qd-master>"
  "QD_WORKER=$<TARGET_FILE:qd-worker>"
  "QD_RUN=$<TARGET_FILE:qd-run>"
  "QD_ARCHIVE=$<TARGET_FILE:qd-archive>"
  "QD_TOP=$<TARGET_FILE:qd-top>"
  "QD_LOG=$<TARGET_FILE:qd-log>"
  "QD_WIRE_SAMPLE=$<TARGET_FILE:qd-wire-sample>"
  "QD_ARCHIVE_CHECK=$<TARGET_FILE:qd-archive-check>"
  "QD_PNG_PROBE=$<TARGET_FILE:qd-png-probe>"
  "QD_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "QD_TOOLS_TEST_DIR=${CMAKE_CURRENT_SOURCE_DIR}"
  "QD_LCM_LOGGER=${QDT_LCM_LOGGER}"
  "QD_LCM_LOGPLAYER=${QDT_LCM_LOGPLAYER}"
  "QD_WIRE_JAR=${_wire_jar}"
  "QD_LCM_JAR=${_lcm_jar}"
  "QD_JAVAC=${_javac}"
  "QD_JAVA=${_java}")

# Scripts: exit 77 means skipped (no namespaces, no JDK, no lcm-logger).
# The ASan pass runs the two that parse what the programs wrote (checkpoints, LCM logs).
qdfleet_timeout(tools_timeout 120)
foreach(script help archive lcm_log multihost java_wire)
  set(labels integration tools)
  if(script STREQUAL archive OR script STREQUAL lcm_log)
    list(APPEND labels asan)
  endif()
  add_test(NAME tools_${script} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${script}.sh)
  set_tests_properties(tools_${script} PROPERTIES ENVIRONMENT "${QD_TOOLS_ENV};QD_TIME_SCALE=${QDFLEET_TIME_SCALE}"
                       TIMEOUT ${tools_timeout} LABELS "${labels}" SKIP_RETURN_CODE 77)
endforeach()
add_dependencies(test-pass-asan qd-log qd-top qd-wire-sample qd-archive-check qd-png-probe)
if(TARGET qdfleet_wire_jar)
  add_dependencies(test-pass-asan qdfleet_wire_jar)
endif()
