# Every algorithm and what they share: each .cc of this folder (an algorithm is its files
# and its row in registry.cc).
file(GLOB EMITTER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(qdfleet_emitters STATIC ${EMITTER_SOURCES})
target_link_libraries(qdfleet_emitters PUBLIC qdfleet_archive qdfleet_learning qdfleet_tasks PRIVATE PkgConfig::NANOFLANN Threads::Threads)
