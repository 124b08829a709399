# Operator tools: qd-top (fleet monitor), qd-log (LCM log reader), the metric curves that
# qd-archive and qd-run draw. Included at the end of master/CMakeLists.txt.

# Curves are drawn by qd-archive and at the end of qd-run / qd-master: part of the master
# library, which already links cairo.
target_sources(qdfleet_master PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/curves_plot.cc)

# What monitors and log readers share: wire-type identification, tolerant decoding, and
# the fleet view that qd-top renders.
add_library(qdfleet_tools STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/wire_catalog.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/fleet_view.cc
)
target_include_directories(qdfleet_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qdfleet_tools PUBLIC qdfleet_common)

add_executable(qd-top ${CMAKE_CURRENT_SOURCE_DIR}/top_main.cc)
target_link_libraries(qd-top PRIVATE qdfleet_tools)

add_executable(qd-log ${CMAKE_CURRENT_SOURCE_DIR}/log_main.cc)
target_link_libraries(qd-log PRIVATE qdfleet_tools)

install(TARGETS qd-top qd-log RUNTIME DESTINATION bin)
