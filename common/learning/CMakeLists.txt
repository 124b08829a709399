# Deep-RL learning, which the master's emitters and the workers both run: the networks (MLPs,
# Adam), TD3's and SAC's losses, trajectories, the replay buffer, the TD3 and SAC learners,
# PBT's agents and their training units, and the policy-gradient variation of PGA-ME.
add_library(qdfleet_learning STATIC
  policy_improvement.cc
  trajectory.cc
  replay_buffer.cc
  td3.cc
  sac.cc
  agent.cc
  training_work.cc
  agent_unit.cc
)
target_link_libraries(qdfleet_learning PUBLIC qdfleet_common qdfleet_lcm_types)
