# Persistence (protobuf) and wire (LCM) types. Both are generated into the build tree.

# --- protobuf: experiment config (one file per emitter under emitters/) and checkpoint --
# Generated with the repository root as import path, so that code includes them by their
# path: #include "proto/emitters/memes.pb.h".
set(PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(GLOB_RECURSE PROTO_FILES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
file(GLOB EMITTER_PROTOS CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/emitters/*.proto)
# Every generated file depends on all of them: imports are few and the set is small.
set(PROTO_PATHS)
foreach(p ${PROTO_FILES})
  list(APPEND PROTO_PATHS ${PROJECT_SOURCE_DIR}/${p})
endforeach()
# config.proto as protoc reads it: with the algorithms' members of EmitterConfig filled in
# from the files of emitters/ (emitter_kinds.cmake). Its root comes first on the import path,
# so that every import of "proto/config.proto" finds this one.
set(PROTO_SOURCE_ROOT ${PROTO_OUT}/source)
set(CONFIG_PROTO ${PROTO_SOURCE_ROOT}/proto/config.proto)
set(PROTO_SOURCE_ROOT ${PROTO_SOURCE_ROOT} PARENT_SCOPE)  # for the tests' own messages
set(CONFIG_PROTO ${CONFIG_PROTO} PARENT_SCOPE)
string(JOIN "|" EMITTER_PROTOS_ARGUMENT ${EMITTER_PROTOS})  # one shell argument
add_custom_command(
  OUTPUT ${CONFIG_PROTO}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROTO_SOURCE_ROOT}/proto
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/config.proto -DOUT=${CONFIG_PROTO}
          -DROOT=${PROJECT_SOURCE_DIR} -DEMITTERS=${EMITTER_PROTOS_ARGUMENT}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/emitter_kinds.cmake
  DEPENDS ${PROTO_PATHS} ${CMAKE_CURRENT_SOURCE_DIR}/emitter_kinds.cmake
  COMMENT "EmitterConfig's algorithms"
  VERBATIM)
set(PROTO_SRCS)
foreach(p ${PROTO_FILES})
  string(REGEX REPLACE "\\.proto$" "" stem ${p})
  set(cc ${PROTO_OUT}/${stem}.pb.cc)
  set(h ${PROTO_OUT}/${stem}.pb.h)
  set(input ${PROJECT_SOURCE_DIR}/${p})
  if(p STREQUAL "proto/config.proto")
    set(input ${CONFIG_PROTO})
  endif()
  add_custom_command(
    OUTPUT ${cc} ${h}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROTO_OUT}
    COMMAND protobuf::protoc --cpp_out=${PROTO_OUT} -I ${PROTO_SOURCE_ROOT} -I ${PROJECT_SOURCE_DIR} ${input}
    DEPENDS ${PROTO_PATHS} ${CONFIG_PROTO}
    COMMENT "protoc ${p}")
  list(APPEND PROTO_SRCS ${cc})
endforeach()
add_library(qdfleet_proto STATIC ${PROTO_SRCS})
target_include_directories(qdfleet_proto PUBLIC ${PROTO_OUT})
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
# Each type's field layout, for the bounds check before decoding (common/wire/wire_guard.h).
set(LCM_LAYOUTS ${LCM_OUT}/qdwire/wire_layouts.inc)
string(JOIN "|" LCM_TYPES_ARGUMENT ${LCM_TYPES})  # one shell argument
add_custom_command(
  OUTPUT ${LCM_LAYOUTS}
  COMMAND ${CMAKE_COMMAND} -DOUT=${LCM_LAYOUTS} -DTYPES=${LCM_TYPES_ARGUMENT} -P ${CMAKE_CURRENT_SOURCE_DIR}/lcm_layouts.cmake
  DEPENDS ${LCM_TYPES} ${CMAKE_CURRENT_SOURCE_DIR}/lcm_layouts.cmake
  COMMENT "LCM field layouts"
  VERBATIM)
add_custom_target(qdfleet_lcm_gen DEPENDS ${LCM_HEADERS} ${LCM_LAYOUTS})
add_library(qdfleet_lcm_types INTERFACE)
add_dependencies(qdfleet_lcm_types qdfleet_lcm_gen)
target_include_directories(qdfleet_lcm_types INTERFACE ${LCM_OUT})
target_link_libraries(qdfleet_lcm_types INTERFACE PkgConfig::LCM)
include(java.cmake)
