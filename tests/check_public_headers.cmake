# Fails when a public header holds compiler-specific code: compilers accept
# __builtin_*, [[gnu::...]] and __attribute__ silently, so the strict
# compile of each header alone would not catch them.
# cmake -DHEADERS=dir -P check_public_headers.cmake
file(GLOB headers ${HEADERS}/*.h)
set(found "")
foreach(h ${headers})
  file(STRINGS ${h} lines REGEX "__builtin_|gnu::|__attribute__|__declspec")
  foreach(l ${lines})
    string(APPEND found "\n${h}: ${l}")
  endforeach()
endforeach()
if(found)
  message(FATAL_ERROR "compiler-specific code in public headers:${found}")
endif()
list(LENGTH headers n)
message(STATUS "${n} public headers, none with compiler-specific code")
