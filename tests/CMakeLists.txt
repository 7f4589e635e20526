include(GoogleTest)
# One test program per library place; CLI tests run the built planet-tile.
function(planet_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE planet::planet planet_warnings GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/libplanet/src)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

planet_test(mapping_test mapping_test.cc)
planet_test(distortion_test distortion_test.cc)
planet_test(body_test body_test.cc)
target_link_libraries(body_test PRIVATE PkgConfig::GeographicLib)
planet_test(tile_test tile_test.cc)
