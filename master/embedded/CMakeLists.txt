# qd-run, the embedded mode: the one program that links the master and the worker side,
# which share an in-process LCM bus (memq://).
add_executable(qd-run qd_run_main.cc)
target_link_libraries(qd-run PRIVATE qdfleet_launch qdfleet_worker)
install(TARGETS qd-run RUNTIME DESTINATION bin)
