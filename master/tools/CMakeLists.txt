# What monitors and log readers share: wire-type identification, tolerant decoding, and
# the fleet view that qd-top renders.
add_library(qdfleet_tools STATIC
  wire_catalog.cc
  fleet_view.cc
)
target_link_libraries(qdfleet_tools PUBLIC qdfleet_wire)

add_executable(qd-archive qd_archive_main.cc)
target_link_libraries(qd-archive PRIVATE qdfleet_run qdfleet_plot)
add_executable(qd-top qd_top_main.cc)
target_link_libraries(qd-top PRIVATE qdfleet_tools)
add_executable(qd-log qd_log_main.cc)
target_link_libraries(qd-log PRIVATE qdfleet_tools)
install(TARGETS qd-archive qd-top qd-log RUNTIME DESTINATION bin)
