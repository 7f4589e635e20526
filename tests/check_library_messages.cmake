# Fails when a string literal in the library's sources names a command-line
# flag ("--force", "-j"): the library names its options by their library
# names (PyramidBuildOptions::force) and planet-tile maps them to flags
# (tools/planet-tile/cli_util.h, InCliTerms). Comment lines are skipped.
# cmake -DSOURCES=dir -DHEADERS=dir -P check_library_messages.cmake
file(GLOB files ${SOURCES}/*.cc ${SOURCES}/*.h ${HEADERS}/*.h)
set(found "")
foreach(f ${files})
  file(STRINGS ${f} lines REGEX "\"[^\"]*(--[a-z]|-j )")
  foreach(l ${lines})
    if(NOT l MATCHES "^[ \t]*//")
      string(APPEND found "\n${f}: ${l}")
    endif()
  endforeach()
endforeach()
if(found)
  message(FATAL_ERROR "library strings that name command-line flags:${found}")
endif()
list(LENGTH files n)
message(STATUS "${n} library files, no command-line flags in their strings")
