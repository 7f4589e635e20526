# Sanitizer and fuzzing instrumentation (docs/reliability.md).
#
# PLANET_SANITIZE=address,undefined compiles and links every target of the
# project with those sanitizers; UBSan stops at the first finding
# (-fno-sanitize-recover=all), so a finding fails the test that hit it.
# PLANET_BUILD_FUZZERS adds libFuzzer's coverage instrumentation
# (-fsanitize=fuzzer-no-link) to the same code, so that the fuzz targets
# (fuzz/) see coverage of the library they call; it needs clang.
# Third-party libraries stay as Debian ships them (uninstrumented).
set(PLANET_SANITIZER_FLAGS "")
if(PLANET_SANITIZE)
  list(APPEND PLANET_SANITIZER_FLAGS -fsanitize=${PLANET_SANITIZE} -fno-sanitize-recover=all
       -fno-omit-frame-pointer)
  # Line tables for readable reports, at little compile cost.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    list(APPEND PLANET_SANITIZER_FLAGS -gline-tables-only)
  else()
    list(APPEND PLANET_SANITIZER_FLAGS -g1)
  endif()
endif()
if(PLANET_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PLANET_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(NOT PLANET_SANITIZE)
    message(FATAL_ERROR "PLANET_BUILD_FUZZERS needs PLANET_SANITIZE (e.g. address,undefined): "
                        "a fuzzer without sanitizers misses most memory errors")
  endif()
  list(APPEND PLANET_SANITIZER_FLAGS -fsanitize=fuzzer-no-link)
endif()
if(PLANET_SANITIZER_FLAGS)
  add_compile_options(${PLANET_SANITIZER_FLAGS})
  add_link_options(${PLANET_SANITIZER_FLAGS})
  message(STATUS "libplanet: instrumented with ${PLANET_SANITIZER_FLAGS}")
endif()
# The same flags as one string, for projects configured by tests (the
# find_package consumer links the instrumented static library).
list(JOIN PLANET_SANITIZER_FLAGS " " PLANET_SANITIZER_FLAGS_STRING)
