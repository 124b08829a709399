add_library(qdfleet_archive STATIC
  archive.cc
  cell_locator.cc
  cvt_construction.cc
  cvt_cache.cc
  plane_index.cc
  metrics.cc
  candidate_batch.cc
)
target_link_libraries(qdfleet_archive PUBLIC qdfleet_common qdfleet_variation)
