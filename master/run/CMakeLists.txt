# An experiment and its generations without the fleet (what the emitter tests link), and
# the master's run loop over the fleet.
add_library(qdfleet_experiment STATIC
  experiment_config.cc
  experiment.cc
  generation.cc
  checkpoint.cc
  memory_estimate.cc
)
target_link_libraries(qdfleet_experiment PUBLIC qdfleet_emitters qdfleet_common qdfleet_proto)

add_library(qdfleet_run STATIC
  scheduler.cc
  trajectory_assembly.cc
  fleet_variation.cc
  fleet_training.cc
  fleet_routes.cc
  parent_announcer.cc
  batches_in_flight.cc
  worker_roster.cc
  run_outputs.cc
  master.cc
  run_reporter.cc
  json.cc
  reevaluation.cc
  output_directory.cc
)
target_link_libraries(qdfleet_run PUBLIC qdfleet_experiment qdfleet_wire)

# What qd-master and qd-run share at start-up and at the end (options, output directory,
# signals, the pictures): the one part of a run that draws.
add_library(qdfleet_launch STATIC launch.cc)
target_link_libraries(qdfleet_launch PUBLIC qdfleet_run PRIVATE qdfleet_plot)

add_executable(qd-master qd_master_main.cc)
target_link_libraries(qd-master PRIVATE qdfleet_launch)
install(TARGETS qd-master RUNTIME DESTINATION bin)
