# Persistence (protobuf) and wire (LCM) types. Both are generated into the build tree.

# --- protobuf: experiment config and checkpoint --------------------------------------
set(PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${PROTO_OUT}/qdfleet)
set(PROTO_FILES config.proto checkpoint.proto)
set(PROTO_SRCS)
foreach(p ${PROTO_FILES})
  get_filename_component(stem ${p} NAME_WE)
  set(cc ${PROTO_OUT}/qdfleet/${stem}.pb.cc)
  set(h ${PROTO_OUT}/qdfleet/${stem}.pb.h)
  add_custom_command(
    OUTPUT ${cc} ${h}
    COMMAND protobuf::protoc --cpp_out=${PROTO_OUT}/qdfleet -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${p}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${p} ${PROTO_FILES}
    COMMENT "protoc ${p}")
  list(APPEND PROTO_SRCS ${cc})
endforeach()
add_library(qdfleet_proto STATIC ${PROTO_SRCS})
target_include_directories(qdfleet_proto PUBLIC ${PROTO_OUT} ${PROTO_OUT}/qdfleet)
target_link_libraries(qdfleet_proto PUBLIC protobuf::libprotobuf)
target_compile_options(qdfleet_proto PRIVATE -w)
set_target_properties(qdfleet_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- LCM wire types --------------------------------------------------------------------
file(GLOB LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lcm/*.lcm)
set(LCM_OUT ${CMAKE_CURRENT_BINARY_DIR}/lcmgen)
set(LCM_HEADERS)
foreach(t ${LCM_TYPES})
  get_filename_component(stem ${t} NAME_WE)
  set(h ${LCM_OUT}/qdwire/${stem}.hpp)
  add_custom_command(
    OUTPUT ${h}
    COMMAND ${LCM_GEN} -x --cpp-hpath ${LCM_OUT} ${t}
    DEPENDS ${t}
    COMMENT "lcm-gen ${stem}")
  list(APPEND LCM_HEADERS ${h})
endforeach()
add_custom_target(qdfleet_lcm_gen DEPENDS ${LCM_HEADERS})
add_library(qdfleet_wire INTERFACE)
add_dependencies(qdfleet_wire qdfleet_lcm_gen)
target_include_directories(qdfleet_wire INTERFACE ${LCM_OUT})
target_link_libraries(qdfleet_wire INTERFACE PkgConfig::LCM)
include(java.cmake)
