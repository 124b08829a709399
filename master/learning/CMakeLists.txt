# Deep-RL learners: replay buffer, TD3, their losses, QD-PG's state archive (networks:
# common/nn/).
add_library(qdfleet_learning STATIC
  trajectory.cc
  replay_buffer.cc
  td3.cc
  sac.cc
  agent.cc
  training_work.cc
  agent_unit.cc
  state_archive.cc
)
target_link_libraries(qdfleet_learning PUBLIC qdfleet_common qdfleet_lcm_types PRIVATE PkgConfig::NANOFLANN)
