# The library: planet::planet.
add_library(planet
  src/mapping.cc
  src/distortion.cc
  src/body.cc
  src/tile.cc
  src/tile_cover.cc
)
add_library(planet::planet ALIAS planet)
set_target_properties(planet PROPERTIES EXPORT_NAME planet OUTPUT_NAME planet)
target_include_directories(planet PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(planet PUBLIC cxx_std_20)
target_link_libraries(planet PRIVATE planet_warnings PkgConfig::GeographicLib)

install(TARGETS planet EXPORT libplanetTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/planet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
