pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
add_library(qdfleet_plot STATIC
  archive_plot.cc
  curves_plot.cc
)
target_link_libraries(qdfleet_plot PUBLIC qdfleet_archive qdfleet_tasks PRIVATE PkgConfig::CAIRO)
