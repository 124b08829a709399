# Writes proto/config.proto with its algorithms filled in (cmake -P): each file of
# proto/emitters/ that holds an algorithm's message names its member of EmitterConfig's
# `kind` oneof in a line of its own,
#   // EmitterConfig.kind: MapElites map_elites = 1;
# and here those members go in at config.proto's line "// @emitter-kinds" (by field number)
# and their files' imports at "// @emitter-imports". So a new algorithm edits no shared file;
# protoc refuses two members of one name or number.
#   -DIN=config.proto -DOUT=generated file -DROOT=repository root -DEMITTERS="a.proto|b.proto"
string(REPLACE "|" ";" emitters "${EMITTERS}")
set(members)
set(imports "")
foreach(file ${emitters})
  file(STRINGS ${ROOT}/${file} lines REGEX "^// EmitterConfig\\.kind: ")
  if(NOT lines)
    continue()
  endif()
  string(APPEND imports "import \"${file}\";\n")
  foreach(line ${lines})
    # Its member, without the final ';' (which file(STRINGS) gives escaped).
    string(REGEX REPLACE "^// EmitterConfig\\.kind: *" "" member "${line}")
    if(NOT member MATCHES "^([A-Za-z0-9_.]+ [a-z0-9_]+ = ([0-9]+))[^0-9A-Za-z_]*$")
      message(FATAL_ERROR "${file}: '${line}' is not '// EmitterConfig.kind: Message name = N;'")
    endif()
    set(member "${CMAKE_MATCH_1}")
    set(number "${CMAKE_MATCH_2}")
    list(APPEND members "${number}|${member}")
  endforeach()
endforeach()
list(SORT members COMPARE NATURAL)  # by field number
set(kinds "")
foreach(m ${members})
  string(REGEX REPLACE "^[0-9]+\\|" "" member "${m}")
  string(APPEND kinds "    ${member};\n")
endforeach()
file(READ ${IN} text)
foreach(mark "// @emitter-imports" "    // @emitter-kinds")
  string(FIND "${text}" "${mark}\n" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "${IN} lacks the line '${mark}'")
  endif()
endforeach()
string(REPLACE "// @emitter-imports\n" "${imports}" text "${text}")
string(REPLACE "    // @emitter-kinds\n" "${kinds}" text "${text}")
file(WRITE ${OUT}.new "${text}")
# Rewritten only when it changes, so that a touched emitter file rebuilds no more than it must.
file(COPY_FILE ${OUT}.new ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.new)
