# Java classes of the LCM wire types, packed as qdwire.jar in the build root, so that
# lcm-spy (deploy/lcm-spy.sh puts the jar on its CLASSPATH) decodes every channel field by
# field. Built only where a JDK and LCM's Java library (Debian: liblcm-java, lcm.jar) are
# present; otherwise skipped with a note, and the Java test is skipped too.
# Included at the end of proto/CMakeLists.txt (needs LCM_TYPES from there).

find_package(Java COMPONENTS Development QUIET)
find_file(QDFLEET_LCM_JAR lcm.jar
  HINTS ENV LCM_JAR_DIR
  PATHS /usr/share/java /usr/local/share/java /usr/lib/java
  DOC "LCM's Java library (lcm.jar), for the wire-type jar and lcm-spy")

set_property(GLOBAL PROPERTY QDFLEET_WIRE_JAR "")
if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND QDFLEET_LCM_JAR)
  set(_java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)
  set(_wire_jar ${CMAKE_BINARY_DIR}/qdwire.jar)
  set(_java_srcs)
  foreach(t ${LCM_TYPES})
    get_filename_component(stem ${t} NAME_WE)
    list(APPEND _java_srcs ${_java_dir}/src/qdwire/${stem}.java)
  endforeach()
  add_custom_command(
    OUTPUT ${_java_srcs}
    COMMAND ${LCM_GEN} -j --jpath ${_java_dir}/src ${LCM_TYPES}
    DEPENDS ${LCM_TYPES}
    COMMENT "lcm-gen -j (Java wire types)")
  add_custom_command(
    OUTPUT ${_wire_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${_java_dir}/classes
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_java_dir}/classes
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -encoding UTF-8 -cp ${QDFLEET_LCM_JAR} -d ${_java_dir}/classes ${_java_srcs}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${_wire_jar} -C ${_java_dir}/classes .
    DEPENDS ${_java_srcs}
    COMMENT "javac + jar: qdwire.jar for lcm-spy")
  add_custom_target(qdfleet_wire_jar ALL DEPENDS ${_wire_jar})
  set_property(GLOBAL PROPERTY QDFLEET_WIRE_JAR ${_wire_jar})
  set_property(GLOBAL PROPERTY QDFLEET_LCM_JAR ${QDFLEET_LCM_JAR})
  set_property(GLOBAL PROPERTY QDFLEET_JAVAC ${Java_JAVAC_EXECUTABLE})
  set_property(GLOBAL PROPERTY QDFLEET_JAVA ${Java_JAVA_EXECUTABLE})
  message(STATUS "qdwire.jar for lcm-spy: ${_wire_jar} (lcm.jar: ${QDFLEET_LCM_JAR})")
else()
  message(STATUS "qdwire.jar for lcm-spy: skipped (needs a JDK and lcm.jar; Debian: default-jdk-headless liblcm-java)")
endif()
