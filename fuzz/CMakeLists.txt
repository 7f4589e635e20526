# libFuzzer targets for every parser of outside data (docs/reliability.md).
# Built only with PLANET_BUILD_FUZZERS (clang, with PLANET_SANITIZE), so the
# library they call carries the same sanitizers and coverage.
#
# Each target gets two CTest tests:
#   fuzz.NAME.corpus  runs every seed (corpus/NAME) and every past finding
#                     (regressions/NAME) once: a regression test;
#   fuzz.NAME         fuzzes for PLANET_FUZZ_SECONDS from those inputs; any
#                     crash, leak, sanitizer report or broken invariant fails
#                     it, and the input is saved under findings/ in the build
#                     directory (copy it into regressions/NAME and add a test).
set(PLANET_FUZZ_SECONDS 15 CACHE STRING "Seconds each fuzz target runs under CTest")

function(planet_fuzzer name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LIBS;SEEDS")
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE planet::planet planet_warnings ${arg_LIBS})
  target_compile_definitions(${name} PRIVATE FMT_EXCEPTIONS=1)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${arg_SEEDS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${name})
  set(findings ${CMAKE_CURRENT_BINARY_DIR}/findings)
  file(MAKE_DIRECTORY ${work} ${findings})
  add_test(NAME fuzz.${name}.corpus COMMAND ${name} -runs=0 -rss_limit_mb=2048 ${inputs})
  # The first directory receives what the run finds interesting; the
  # committed corpus stays as it is.
  add_test(NAME fuzz.${name}
    COMMAND ${name} -max_total_time=${PLANET_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
            -print_final_stats=1 -artifact_prefix=${findings}/${name}- ${work} ${inputs})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  set_tests_properties(fuzz.${name}.corpus PROPERTIES LABELS fuzz)
endfunction()

planet_fuzzer(fuzz_geotiff SEEDS ${PROJECT_SOURCE_DIR}/tests/data/bad)
planet_fuzzer(fuzz_manifest)
planet_fuzzer(fuzz_tile_key)
planet_fuzzer(fuzz_tile_decode)
planet_fuzzer(fuzz_archive)
if(PLANET_BUILD_TOOLS)
  planet_fuzzer(fuzz_http LIBS planet_server)
  planet_fuzzer(fuzz_tile_service LIBS planet_server nlohmann_json::nlohmann_json PkgConfig::libdeflate)
endif()

# Writes the seed corpus (corpus/) from scratch: fuzz_make_seeds DIR.
add_executable(fuzz_make_seeds make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE planet::planet planet_warnings planet_geotiff)
target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
