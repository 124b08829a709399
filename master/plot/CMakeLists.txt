pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(PNG REQUIRED)
add_library(qdfleet_plot STATIC
  archive_plot.cc
  curves_plot.cc
  png_file.cc
)
target_link_libraries(qdfleet_plot PUBLIC qdfleet_archive qdfleet_tasks PRIVATE PkgConfig::CAIRO PNG::PNG)
