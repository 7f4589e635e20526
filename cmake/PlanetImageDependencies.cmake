# libtiff and libgeotiff (georeferencing) and the tile stores' libraries.
# Shared by the build and by the installed libplanetConfig.cmake (a static
# libplanet needs them to link; OpenImageIO it does not: the library loads it
# at run time from its module, planet_oiio.so, see PlanetOpenImageIO.cmake).
find_package(TIFF REQUIRED)
# libgeotiff-dev ships neither a CMake config nor a .pc file.
find_path(GEOTIFF_INCLUDE_DIR geotiff.h PATH_SUFFIXES geotiff REQUIRED)
find_library(GEOTIFF_LIBRARY geotiff REQUIRED)
if(NOT TARGET planet_geotiff)
  add_library(planet_geotiff INTERFACE IMPORTED)
  set_target_properties(planet_geotiff PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${GEOTIFF_INCLUDE_DIR}/.."
    INTERFACE_LINK_LIBRARIES "${GEOTIFF_LIBRARY};TIFF::TIFF")
endif()
# Tile stores: PNG (libpng reads, libdeflate writes), zlib, Zstandard, SQLite.
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(zstd CONFIG REQUIRED)
# libdeflate (PNG and deflate tiles): no CMake config in Debian 12's 1.14.
find_package(PkgConfig REQUIRED)
pkg_check_modules(libdeflate REQUIRED QUIET IMPORTED_TARGET libdeflate)
find_package(SQLite3 REQUIRED)
