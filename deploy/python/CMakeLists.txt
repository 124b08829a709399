# The qdfleet Python package: build/python/qdfleet (the pure-Python half copied from
# deploy/python/qdfleet, the native half _qdfleet built here). PYTHONPATH=build/python
# imports it from the build tree; cmake --install installs it for Debian's python3.
set(QDFLEET_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/qdfleet)
pybind11_add_module(_qdfleet MODULE NO_EXTRAS qdfleet_module.cc)
target_link_libraries(_qdfleet PRIVATE qdfleet_embedded qdfleet_run)
set_target_properties(_qdfleet PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${QDFLEET_PYTHON_DIR})

file(GLOB QDFLEET_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/qdfleet/*.py)
foreach(source ${QDFLEET_PYTHON_SOURCES})
  get_filename_component(name ${source} NAME)
  configure_file(${source} ${QDFLEET_PYTHON_DIR}/${name} COPYONLY)
endforeach()

# Under /usr/local (the default prefix) this is on Debian's python3 path.
set(QDFLEET_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
install(TARGETS _qdfleet LIBRARY DESTINATION ${QDFLEET_PYTHON_INSTALL_DIR}/qdfleet)
install(FILES ${QDFLEET_PYTHON_SOURCES} DESTINATION ${QDFLEET_PYTHON_INSTALL_DIR}/qdfleet)
