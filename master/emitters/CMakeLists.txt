add_library(qdfleet_emitters STATIC
  emitter.cc
  isoline.cc
  mutation.cc
  map_elites.cc
  me_sampling.cc
  es_optimizer.cc
  cma_es.cc
  cma_me.cc
  novelty_archive.cc
  es_member.cc
  es_family.cc
  me_es.cc
  memes.cc
  pga_me.cc
  policy_gradient.cc
  state_archive.cc
  qd_pg.cc
  pbt_selection.cc
  pbt_me.cc
  registry.cc
)
target_link_libraries(qdfleet_emitters PUBLIC qdfleet_archive qdfleet_learning qdfleet_tasks PRIVATE PkgConfig::NANOFLANN Threads::Threads)
