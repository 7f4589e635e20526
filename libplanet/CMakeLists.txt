# The library: planet::planet.
add_library(planet
  src/mapping.cc
  src/distortion.cc
  src/raster.cc
  src/geotiff.cc
  src/body.cc
  src/tile.cc
  src/tile_cover.cc
  src/resample.cc
  src/image_io.cc
  src/tile_codec.cc
  src/store.cc
  src/pyramid.cc
  src/pyramid_partition.cc
  src/pyramid_sample.cc
  src/tile_cache.cc
)
add_library(planet::planet ALIAS planet)
set_target_properties(planet PROPERTIES EXPORT_NAME planet OUTPUT_NAME planet)
target_include_directories(planet PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(planet PUBLIC cxx_std_20)
# OpenImageIO's headers switch fmt to header-only without exceptions: keep
# them on, or a bad runtime format string aborts the process.
target_compile_definitions(planet PRIVATE FMT_EXCEPTIONS=1)
target_link_libraries(planet PRIVATE $<BUILD_INTERFACE:planet_warnings>
  PkgConfig::GeographicLib OpenImageIO::OpenImageIO planet_geotiff Threads::Threads
  PNG::PNG ZLIB::ZLIB PkgConfig::libdeflate zstd::libzstd_shared SQLite::SQLite3 $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

install(TARGETS planet EXPORT libplanetTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/planet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# find_package(libplanet) support.
include(CMakePackageConfigHelpers)
set(PLANET_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/libplanet)
install(EXPORT libplanetTargets NAMESPACE planet:: DESTINATION ${PLANET_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/libplanetConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/libplanetConfig.cmake INSTALL_DESTINATION ${PLANET_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/libplanetConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libplanetConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/libplanetConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/PlanetImageDependencies.cmake DESTINATION ${PLANET_CMAKE_DIR})
