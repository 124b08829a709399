qdfleet_add_test(physics_model_test.cc qdfleet_evaluators)
qdfleet_add_test(physics_episode_test.cc THREADS qdfleet_evaluators)

# End to end: a short MAP-Elites run of ant_omni through qd-run.
add_test(NAME physics_ant_omni_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ant_omni_run.sh $<TARGET_FILE:qd-run>)
qdfleet_timeout(ant_omni_timeout 240)
# Two evaluation threads that compute all the time: two of ctest's slots.
set_tests_properties(physics_ant_omni_run PROPERTIES TIMEOUT ${ant_omni_timeout} LABELS integration PROCESSORS 2)
