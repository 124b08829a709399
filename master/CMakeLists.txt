add_library(qdfleet_master STATIC
  cell_locator.cc
  archive.cc
  metrics.cc
  isoline.cc
  map_elites.cc
  candidate_batch.cc
  emitter.cc
  es_member.cc
  es_family.cc
  me_es.cc
  memes.cc
  me_sampling.cc
  scheduler.cc
  checkpoint.cc
  master.cc
  experiment.cc
  launch.cc
  reevaluation.cc
  archive_plot.cc
  es_optimizer.cc
  novelty_archive.cc
)
target_include_directories(qdfleet_master PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
target_link_libraries(qdfleet_master PUBLIC qdfleet_common PRIVATE PkgConfig::CAIRO)

add_executable(qd-master master_main.cc)
target_link_libraries(qd-master PRIVATE qdfleet_master)

# Embedded mode: master and worker threads in one process over memq://.
add_executable(qd-run run_main.cc)
target_link_libraries(qd-run PRIVATE qdfleet_master qdfleet_worker)

install(TARGETS qd-master qd-run RUNTIME DESTINATION bin)

add_executable(qd-archive archive_main.cc)
target_link_libraries(qd-archive PRIVATE qdfleet_master)
install(TARGETS qd-archive RUNTIME DESTINATION bin)
include(tools.cmake)
