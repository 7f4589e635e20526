# OpenImageIO (pixels), libtiff and libgeotiff (georeferencing). Shared by the
# build and by the installed libplanetConfig.cmake.
find_package(OpenImageIO CONFIG REQUIRED)
# Debian's OpenImageIO exports /usr/include/opencv4, which does not exist and
# breaks CMake's generate step: drop it.
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(dirs OpenImageIO::OpenImageIO ${prop})
  if(dirs)
    list(REMOVE_ITEM dirs /usr/include/opencv4)
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${prop} "${dirs}")
  endif()
endforeach()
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
# Tile stores: PNG, zlib and Zstandard tile encodings, SQLite archives.
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(zstd CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
