# The library: planet::planet.
add_library(planet
  src/mapping.cc
  src/distortion.cc
  src/raster.cc
  src/raster_stream.cc
  src/raster_gdal.cc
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
  src/module_loader.cc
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

# planet_module(NAME HEADER SOURCE LINK...): planet_NAME.so, a module the
# library loads on first use (src/module_loader.cc), installed in
# <libdir>/libplanet/. Its interface version is a hash of the boundary's
# HEADER and the project's version; the library learns the module's build
# and install paths and its version through PLANET_<NAME>_* definitions.
function(planet_module name header source)
  string(TOUPPER ${name} upper)
  add_library(planet_${name} MODULE ${source})
  set_target_properties(planet_${name} PROPERTIES PREFIX "" OUTPUT_NAME planet_${name}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_link_libraries(planet_${name} PRIVATE $<BUILD_INTERFACE:planet_warnings> ${ARGN})
  file(SHA256 ${CMAKE_CURRENT_SOURCE_DIR}/${header} header_hash)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${header})
  string(SHA256 abi "${header_hash} ${PROJECT_VERSION}")
  string(SUBSTRING "${abi}" 0 15 abi)
  file(RELATIVE_PATH from_bindir ${CMAKE_INSTALL_FULL_BINDIR}
       ${CMAKE_INSTALL_FULL_LIBDIR}/libplanet/planet_${name}.so)
  foreach(target planet planet_${name})
    target_compile_definitions(${target} PRIVATE PLANET_${upper}_ABI=0x${abi}ULL)
  endforeach()
  # For tests that call the module's table to compare with it.
  set_property(GLOBAL PROPERTY PLANET_${upper}_ABI 0x${abi}ULL)
  target_compile_definitions(planet PRIVATE
    "PLANET_${upper}_BUILD_PATH=\"$<TARGET_FILE:planet_${name}>\""
    "PLANET_${upper}_INSTALL_PATH=\"${CMAKE_INSTALL_FULL_LIBDIR}/libplanet/planet_${name}.so\""
    "PLANET_${upper}_FROM_BINDIR=\"${from_bindir}\"")
  add_dependencies(planet planet_${name})
  install(TARGETS planet_${name} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/libplanet
          COMPONENT runtime)
endfunction()
# planet_without_module(NAME): the library built without planet_NAME.so.
function(planet_without_module name)
  string(TOUPPER ${name} upper)
  target_compile_definitions(planet PRIVATE PLANET_WITHOUT_${upper}=1 PLANET_${upper}_ABI=0ULL
    "PLANET_${upper}_BUILD_PATH=\"\"" "PLANET_${upper}_INSTALL_PATH=\"\""
    "PLANET_${upper}_FROM_BINDIR=\"\"")
endfunction()

# OpenImageIO (src/oiio_module.h: its 260 libraries cost every process
# 0.45 s at start): image formats other than TIFF, JPEG and PNG, PNG output.
if(PLANET_WITH_OPENIMAGEIO)
  planet_module(oiio src/oiio_module.h src/oiio_module.cc OpenImageIO::OpenImageIO)
  # OpenImageIO's headers switch fmt to header-only without exceptions: keep
  # them on, or a bad runtime format string aborts the process.
  target_compile_definitions(planet_oiio PRIVATE FMT_EXCEPTIONS=1)
else()
  planet_without_module(oiio)
endif()
# GDAL (src/gdal_module.h): rasters of every format it reads (VRT, HGT,
# NetCDF, GRD, JPEG 2000, HDF5, ...).
if(PLANET_WITH_GDAL)
  planet_module(gdal src/gdal_module.h src/gdal_module.cc GDAL::GDAL)
else()
  planet_without_module(gdal)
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
