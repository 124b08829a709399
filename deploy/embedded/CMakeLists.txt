# qd-run, the embedded mode: the one program that links the master and the worker side,
# which share an in-process LCM bus (memq://). Its program is a library too, for the Python
# binding (deploy/python).
add_library(qdfleet_embedded STATIC qd_run.cc)
target_link_libraries(qdfleet_embedded PUBLIC qdfleet_launch qdfleet_worker)

add_executable(qd-run qd_run_main.cc)
target_link_libraries(qd-run PRIVATE qdfleet_embedded)
install(TARGETS qd-run RUNTIME DESTINATION bin)
