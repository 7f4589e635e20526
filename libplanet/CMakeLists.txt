# The library: planet::planet.
add_library(planet
  src/mapping.cc
  src/distortion.cc
  src/raster.cc
  src/raster_stream.cc
  src/geotiff.cc
  src/body.cc
  src/tile.cc
  src/tile_cover.cc
  src/tile_geometry.cc
  src/resample.cc
  src/image_io.cc
  src/tile_codec.cc
  src/store.cc
  src/store_directory.cc
  src/store_archive.cc
  src/manifest.cc
  src/tile_index.cc
  src/atomic_file.cc
  src/beneath.cc
  src/publish.cc
  src/pyramid.cc
  src/level_loop.cc
  src/build_setup.cc
  src/build_record.cc
  src/build_options.cc
  src/pyramid_geometry.cc
  src/interior_store.cc
  src/pyramid_verify.cc
  src/mip.cc
  src/file_crc32.cc
  src/pyramid_partition.cc
  src/pyramid_sample.cc
  src/pyramid_mosaic.cc
  src/mosaic.cc
  src/mosaic_run.cc
  src/vertical.cc
  src/tile_cache.cc
  src/tile_source.cc
  src/tile_source_http.cc
  src/tile_stream.cc
  src/oiio_loader.cc
  src/version.cc
)
add_library(planet::planet ALIAS planet)
set_target_properties(planet PROPERTIES EXPORT_NAME planet OUTPUT_NAME planet)
# The shared library's ABI changes with every 0.x minor release (and with
# every major one after 1.0): its SONAME is libplanet.so.MAJOR.MINOR before
# 1.0, libplanet.so.MAJOR after.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(PLANET_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(PLANET_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
set(PLANET_SOVERSION ${PLANET_SOVERSION} PARENT_SCOPE)
set_target_properties(planet PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PLANET_SOVERSION})
get_target_property(planet_type planet TYPE)
if(planet_type STREQUAL "SHARED_LIBRARY")
  # Calls inside the library stay direct (no PLT for its own functions).
  target_compile_options(planet PRIVATE -fno-semantic-interposition)
endif()
# planet/version.h: the version from project() above, the single source.
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in
  ${CMAKE_CURRENT_BINARY_DIR}/include/planet/version.h @ONLY)
target_include_directories(planet PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(planet PUBLIC cxx_std_20)
target_link_libraries(planet PRIVATE $<BUILD_INTERFACE:planet_warnings>
  PkgConfig::GeographicLib planet_geotiff Threads::Threads ${CMAKE_DL_LIBS}
  PNG::PNG JPEG::JPEG ZLIB::ZLIB PkgConfig::libdeflate zstd::libzstd_shared SQLite::SQLite3 $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>
  $<BUILD_INTERFACE:Boost::headers>)

if(PLANET_WITH_OPENIMAGEIO)
  # OpenImageIO lives in a module that the library loads on first use
  # (src/oiio_module.h: its 260 libraries cost every process 0.45 s at start).
  # The interface version: a hash of the boundary's header and the version.
  add_library(planet_oiio MODULE src/oiio_module.cc)
  set_target_properties(planet_oiio PROPERTIES PREFIX "" OUTPUT_NAME planet_oiio
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  # OpenImageIO's headers switch fmt to header-only without exceptions: keep
  # them on, or a bad runtime format string aborts the process.
  target_compile_definitions(planet_oiio PRIVATE FMT_EXCEPTIONS=1)
  target_link_libraries(planet_oiio PRIVATE $<BUILD_INTERFACE:planet_warnings> OpenImageIO::OpenImageIO)
  file(SHA256 ${CMAKE_CURRENT_SOURCE_DIR}/src/oiio_module.h planet_oiio_header_hash)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS src/oiio_module.h)
  string(SHA256 planet_oiio_abi "${planet_oiio_header_hash} ${PROJECT_VERSION}")
  string(SUBSTRING "${planet_oiio_abi}" 0 15 planet_oiio_abi)
  set(planet_oiio_module_dir ${CMAKE_INSTALL_LIBDIR}/libplanet)
  file(RELATIVE_PATH planet_oiio_from_bindir ${CMAKE_INSTALL_FULL_BINDIR}
       ${CMAKE_INSTALL_FULL_LIBDIR}/libplanet/planet_oiio.so)
  foreach(target planet planet_oiio)
    target_compile_definitions(${target} PRIVATE PLANET_OIIO_ABI=0x${planet_oiio_abi}ULL)
  endforeach()
  # For tests that call the module's table to compare with it.
  set_property(GLOBAL PROPERTY PLANET_OIIO_ABI 0x${planet_oiio_abi}ULL)
  target_compile_definitions(planet PRIVATE
    "PLANET_OIIO_BUILD_PATH=\"$<TARGET_FILE:planet_oiio>\""
    "PLANET_OIIO_INSTALL_PATH=\"${CMAKE_INSTALL_FULL_LIBDIR}/libplanet/planet_oiio.so\""
    "PLANET_OIIO_FROM_BINDIR=\"${planet_oiio_from_bindir}\"")
  add_dependencies(planet planet_oiio)
  install(TARGETS planet_oiio LIBRARY DESTINATION ${planet_oiio_module_dir} COMPONENT runtime)
else()
  target_compile_definitions(planet PRIVATE PLANET_WITHOUT_OIIO=1 PLANET_OIIO_ABI=0ULL
    "PLANET_OIIO_BUILD_PATH=\"\"" "PLANET_OIIO_INSTALL_PATH=\"\"" "PLANET_OIIO_FROM_BINDIR=\"\"")
endif()

# Install components, one Debian package each (docs/packaging.md): runtime
# (the shared library and the module), dev (headers, the static library or
# the .so link, CMake and pkg-config files), tools (planet-tile), viewer.
install(TARGETS planet EXPORT libplanetTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev)
install(DIRECTORY include/planet ${CMAKE_CURRENT_BINARY_DIR}/include/planet
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)

# find_package(libplanet) support. A static libplanet needs its private
# libraries to link (PlanetLinkDependencies.cmake); a shared one does not.
include(CMakePackageConfigHelpers)
set(PLANET_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/libplanet)
install(EXPORT libplanetTargets NAMESPACE planet:: DESTINATION ${PLANET_CMAKE_DIR} COMPONENT dev)
if(planet_type STREQUAL "STATIC_LIBRARY")
  set(PLANET_STATIC_LIBRARY ON)
else()
  set(PLANET_STATIC_LIBRARY OFF)
endif()
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/libplanetConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/libplanetConfig.cmake INSTALL_DESTINATION ${PLANET_CMAKE_DIR})
# 0.x: a minor release may break the API, so only the same major.minor is
# compatible (find_package(libplanet 0.2) refuses 0.1 and 0.3).
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/libplanetConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libplanetConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/libplanetConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/PlanetFind.cmake
  ${PROJECT_SOURCE_DIR}/cmake/PlanetLinkDependencies.cmake
  DESTINATION ${PLANET_CMAKE_DIR} COMPONENT dev)

# pkg-config: libplanet.pc beside the CMake package. A static libplanet adds
# its private libraries (Requires.private, Libs.private: what a link needs);
# a shared one names none, so its consumers need none of their -dev packages.
if(PLANET_STATIC_LIBRARY)
  set(PLANET_PC_PRIVATE "Requires.private: geographiclib libtiff-4 libpng libjpeg zlib libzstd libdeflate sqlite3\nLibs.private: -lgeotiff -ldl -lpthread")
else()
  set(PLANET_PC_PRIVATE "")
endif()
# The prefix is relative to the file's own place, so an installed tree can
# be moved (or installed with --prefix) and still be found.
file(RELATIVE_PATH PLANET_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(${PROJECT_SOURCE_DIR}/cmake/libplanet.pc.in
  ${CMAKE_CURRENT_BINARY_DIR}/libplanet.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libplanet.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
