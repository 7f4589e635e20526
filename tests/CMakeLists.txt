include(GoogleTest)
# One test program per library place; CLI tests run the built planet-tile.
function(planet_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE planet::planet planet_warnings GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/libplanet/src)
  target_compile_definitions(${name} PRIVATE PLANET_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  # Instrumented builds run about 10x slower: a few exhaustive sweeps stop a
  # level earlier there (PLANET_TEST_SANITIZED; the normal build runs them whole).
  if(PLANET_SANITIZE)
    target_compile_definitions(${name} PRIVATE PLANET_TEST_SANITIZED=1)
  endif()
  # PLANET_TEST_PROPERTIES_<name>, when set: test properties for every test
  # of the program (see the renderer's tests below).
  if(DEFINED PLANET_TEST_PROPERTIES_${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${PLANET_TEST_PROPERTIES_${name}})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

planet_test(mapping_test mapping_test.cc)
planet_test(distortion_test distortion_test.cc)
planet_test(raster_test raster_test.cc)
target_link_libraries(raster_test PRIVATE planet_geotiff)
planet_test(raster_stream_test raster_stream_test.cc)
target_link_libraries(raster_stream_test PRIVATE PNG::PNG)
# It compares with OpenImageIO's decoding through the module's table.
get_property(planet_oiio_abi GLOBAL PROPERTY PLANET_OIIO_ABI)
target_compile_definitions(raster_stream_test PRIVATE PLANET_OIIO_ABI=${planet_oiio_abi})
planet_test(resample_test resample_test.cc)
target_link_libraries(resample_test PRIVATE planet_geotiff)

# End-to-end tests of the command line tool.
function(planet_cli_test name)
  planet_test(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE PLANET_TILE_PATH="$<TARGET_FILE:planet-tile>")
  add_dependencies(${name} planet-tile)
endfunction()
planet_cli_test(cli_map_test cli_map_test.cc)
# Rasters through GDAL's module; its test files come from gdal-bin.
planet_cli_test(raster_gdal_test raster_gdal_test.cc)
planet_cli_test(cli_faces_test cli_faces_test.cc)
target_link_libraries(cli_faces_test PRIVATE OpenImageIO::OpenImageIO)
target_compile_definitions(cli_faces_test PRIVATE FMT_EXCEPTIONS=1)

# Every public header compiles alone, strictly, and holds no compiler-
# specific code (an engine includes any of them on its own).
file(GLOB planet_public_headers ${PROJECT_SOURCE_DIR}/libplanet/include/planet/*.h)
list(APPEND planet_public_headers ${PROJECT_BINARY_DIR}/libplanet/include/planet/version.h)
foreach(header ${planet_public_headers})
  get_filename_component(name ${header} NAME)
  get_filename_component(stem ${header} NAME_WE)
  set(unit ${CMAKE_CURRENT_BINARY_DIR}/headers/${stem}.cc)
  file(WRITE ${unit}.new "#include <planet/${name}>\n")
  configure_file(${unit}.new ${unit} COPYONLY)
  add_test(NAME headers.${stem}.compiles_alone
    COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -Wall -Wextra -pedantic -Werror -fsyntax-only
            -I${PROJECT_SOURCE_DIR}/libplanet/include -I${PROJECT_BINARY_DIR}/libplanet/include
            ${unit})
endforeach()
add_test(NAME headers.no_compiler_specific_code
  COMMAND ${CMAKE_COMMAND} -DHEADERS=${PROJECT_SOURCE_DIR}/libplanet/include/planet
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_public_headers.cmake)
# The library's messages name its options, not planet-tile's flags.
add_test(NAME library.messages_name_no_cli_flags
  COMMAND ${CMAKE_COMMAND} -DSOURCES=${PROJECT_SOURCE_DIR}/libplanet/src
          -DHEADERS=${PROJECT_SOURCE_DIR}/libplanet/include/planet
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_library_messages.cmake)

# The installed library as an engine uses it, static and shared, through
# CMake and pkg-config, and the Debian packages (tests/package/).
include(package/PackageTests.cmake)
planet_test(body_test body_test.cc)
target_link_libraries(body_test PRIVATE PkgConfig::GeographicLib)
planet_test(tile_test tile_test.cc)
planet_test(fast_sigmoid_test fast_sigmoid_test.cc)
planet_test(tile_cover_test tile_cover_test.cc)
planet_test(tile_geometry_test tile_geometry_test.cc)
planet_cli_test(cli_query_test cli_query_test.cc)
planet_test(store_test store_test.cc)
target_link_libraries(store_test PRIVATE OpenImageIO::OpenImageIO SQLite::SQLite3)
target_compile_definitions(store_test PRIVATE FMT_EXCEPTIONS=1)
planet_test(store_safety_test store_safety_test.cc)
target_link_libraries(store_safety_test PRIVATE SQLite::SQLite3)
planet_test(pyramid_test pyramid_test.cc)
target_link_libraries(pyramid_test PRIVATE planet_geotiff)
planet_test(regional_build_test regional_build_test.cc)
target_link_libraries(regional_build_test PRIVATE planet_geotiff)
planet_test(partition_test partition_test.cc)
target_link_libraries(partition_test PRIVATE planet_geotiff)
if(PLANET_BUILD_TOOLS)
  planet_cli_test(cli_build_test cli_build_test.cc)
  target_link_libraries(cli_build_test PRIVATE SQLite::SQLite3 ZLIB::ZLIB)
  # Partitions from the command line, and on a one-node Slurm cluster it
  # starts (samples/cluster/ job scripts).
  planet_cli_test(cli_cluster_test cli_cluster_test.cc)
  planet_cli_test(cli_mosaic_test cli_mosaic_test.cc)
  target_link_libraries(cli_mosaic_test PRIVATE planet_geotiff)
  target_compile_definitions(cli_cluster_test PRIVATE PLANET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
planet_test(tile_cache_test tile_cache_test.cc)
target_link_libraries(tile_cache_test PRIVATE ZLIB::ZLIB)
if(PLANET_BUILD_TOOLS)
  planet_test(server_test server_test.cc)
  # The streamer and its sources (a live planet-tile serve among them).
  planet_cli_test(tile_stream_test tile_stream_test.cc)
  planet_cli_test(cli_serve_test cli_serve_test.cc)
  planet_cli_test(cli_publish_test cli_publish_test.cc)
  target_link_libraries(cli_publish_test PRIVATE planet_geotiff)
  target_link_libraries(server_test PRIVATE planet_server planet_geotiff nlohmann_json::nlohmann_json
    PkgConfig::libdeflate)
endif()
# Many inputs: vertical datums, mosaics, builds over them, add.
planet_test(mosaic_test mosaic_test.cc)
target_link_libraries(mosaic_test PRIVATE planet_geotiff)
planet_test(mosaic_run_test mosaic_run_test.cc)
target_link_libraries(mosaic_run_test PRIVATE planet_geotiff)
if(PLANET_BUILD_TOOLS)
  # The corpus of broken inputs (tests/data/bad/) and what build says of each.
  planet_cli_test(cli_bad_input_test cli_bad_input_test.cc)
  target_compile_definitions(cli_bad_input_test PRIVATE
    PLANET_BAD_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/bad")
endif()
# make_bad_inputs writes that corpus; the committed files must be what it writes.
add_executable(make_bad_inputs make_bad_inputs.cc)
target_link_libraries(make_bad_inputs PRIVATE planet_warnings)
add_test(NAME bad_inputs.up_to_date
  COMMAND ${CMAKE_COMMAND} -DGENERATOR=$<TARGET_FILE:make_bad_inputs>
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/bad_inputs -DCOMMITTED=${CMAKE_CURRENT_SOURCE_DIR}/data/bad
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_bad_inputs.cmake)
if(PLANET_BUILD_TOOLS)
  # The server soak (docs/reliability.md): valid, invalid and malicious
  # requests from concurrent clients, plus wrk when installed.
  add_executable(serve_soak serve_soak.cc)
  target_link_libraries(serve_soak PRIVATE planet_warnings nlohmann_json::nlohmann_json Threads::Threads)
  target_compile_definitions(serve_soak PRIVATE PLANET_TILE_PATH="$<TARGET_FILE:planet-tile>"
    PLANET_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  add_dependencies(serve_soak planet-tile)
  find_program(PLANET_WRK wrk)
  set(PLANET_SOAK_SECONDS 12 CACHE STRING "Seconds of the serve.soak test")
  if(PLANET_WRK)
    add_test(NAME serve.soak COMMAND serve_soak --seconds ${PLANET_SOAK_SECONDS} --wrk ${PLANET_WRK})
  else()
    message(STATUS "wrk not found: serve.soak runs the scripted clients only")
    add_test(NAME serve.soak COMMAND serve_soak --seconds ${PLANET_SOAK_SECONDS})
  endif()
  set_tests_properties(serve.soak PROPERTIES TIMEOUT 300)
endif()
if(TARGET planet-view)
  # The renderer sample (samples/planet-view): its level of detail, tile
  # sources and headless renders.
  planet_test(view_terrain_test view_terrain_test.cc)
  target_link_libraries(view_terrain_test PRIVATE planet_view_core)
  if(PLANET_SANITIZE)
    # Mesa's GL driver, loaded with dlopen and unloaded before exit, leaks
    # 112 bytes that LeakSanitizer can only show as "<unknown module>" frames
    # (no name a suppression could match): the renderer's processes run
    # without leak checking; every other sanitizer check stays on
    # (docs/reliability.md).
    set(planet_view_asan
        "ASAN_OPTIONS=detect_leaks=0:check_initialization_order=1:strict_init_order=1:halt_on_error=1")
    set(PLANET_TEST_PROPERTIES_view_render_test ENVIRONMENT ${planet_view_asan})
  endif()
  planet_cli_test(view_render_test view_render_test.cc)
  target_link_libraries(view_render_test PRIVATE planet_geotiff OpenImageIO::OpenImageIO glm::glm)
  target_compile_definitions(view_render_test PRIVATE FMT_EXCEPTIONS=1
    PLANET_VIEW_PATH="$<TARGET_FILE:planet-view>")
  add_dependencies(view_render_test planet-view)
  # The window (GLFW, when built) on a virtual X display: a short flight over
  # a small imagery pyramid, its last frame written.
  find_program(XVFB_RUN xvfb-run)
  if(TARGET glfw AND XVFB_RUN)
    set(window_dir ${CMAKE_CURRENT_BINARY_DIR}/view_window)
    add_test(NAME view_window.pyramid
      COMMAND planet-tile build ${PROJECT_SOURCE_DIR}/data/marble_bluemarble.jpg --global
              --tile-size 64 --max-level 2 -o ${window_dir}/marble --force)
    add_test(NAME view_window.flight
      COMMAND ${XVFB_RUN} -a -s "-screen 0 640x480x24" $<TARGET_FILE:planet-view>
              ${window_dir}/marble --frames 5 --size 320x240 --out ${window_dir}/last.png)
    set_tests_properties(view_window.pyramid PROPERTIES FIXTURES_SETUP planet_view_window)
    set_tests_properties(view_window.flight PROPERTIES FIXTURES_REQUIRED planet_view_window
      FAIL_REGULAR_EXPRESSION "planet-view: (error|warning)")
    if(PLANET_SANITIZE)
      set_tests_properties(view_window.flight PROPERTIES ENVIRONMENT ${planet_view_asan})
    endif()
  endif()
endif()
