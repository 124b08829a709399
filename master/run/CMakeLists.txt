add_library(qdfleet_run STATIC
  experiment_config.cc
  experiment.cc
  checkpoint.cc
  scheduler.cc
  master.cc
  run_reporter.cc
  json.cc
  reevaluation.cc
  launch.cc
)
target_link_libraries(qdfleet_run PUBLIC qdfleet_emitters qdfleet_wire PRIVATE qdfleet_plot)

add_executable(qd-master qd_master_main.cc)
target_link_libraries(qd-master PRIVATE qdfleet_run)
install(TARGETS qd-master RUNTIME DESTINATION bin)
