# The example task plugin: a shared library that needs nothing of qdfleet but its C API
# (common/include/qdfleet/task.h). Built as build/libexample_rastrigin.so.
add_library(example_rastrigin_task MODULE example_rastrigin.cc)
target_link_libraries(example_rastrigin_task PRIVATE qdfleet_task_api)
set_target_properties(example_rastrigin_task PROPERTIES OUTPUT_NAME example_rastrigin PREFIX lib
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
