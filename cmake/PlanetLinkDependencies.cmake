# The libraries libplanet links privately. Shared by the build and by the
# installed libplanetConfig.cmake, which includes this file only for a static
# libplanet (a shared one hides them: consumers need none of their -dev
# packages). OpenImageIO is not among them: the library loads it at run time
# from its module, planet_oiio.so (PlanetOpenImageIO.cmake).
include(${CMAKE_CURRENT_LIST_DIR}/PlanetFind.cmake)
if(NOT TARGET Threads::Threads)
  find_package(Threads QUIET)
endif()
planet_find_pkgconfig(GeographicLib geographiclib libgeographiclib-dev)
planet_find_package(TIFF libtiff-dev)
# libgeotiff-dev ships neither a CMake config nor a .pc file.
find_path(GEOTIFF_INCLUDE_DIR geotiff.h PATH_SUFFIXES geotiff)
find_library(GEOTIFF_LIBRARY geotiff)
if(NOT GEOTIFF_INCLUDE_DIR OR NOT GEOTIFF_LIBRARY)
  planet_dependency_missing(libgeotiff libgeotiff-dev)
elseif(NOT TARGET planet_geotiff)
  add_library(planet_geotiff INTERFACE IMPORTED)
  set_target_properties(planet_geotiff PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${GEOTIFF_INCLUDE_DIR}/.."
    INTERFACE_LINK_LIBRARIES "${GEOTIFF_LIBRARY};TIFF::TIFF")
endif()
# JPEG and PNG inputs decoded row by row (libjpeg-turbo, libpng); tile
# stores: PNG (libpng reads, libdeflate writes), zlib, Zstandard, SQLite.
planet_find_package(JPEG libjpeg-dev)
planet_find_package(PNG libpng-dev)
planet_find_package(ZLIB zlib1g-dev)
planet_find_package(zstd libzstd-dev CONFIG)
# libdeflate: no CMake config in Debian 12's 1.14.
planet_find_pkgconfig(libdeflate libdeflate libdeflate-dev)
planet_find_package(SQLite3 libsqlite3-dev)
