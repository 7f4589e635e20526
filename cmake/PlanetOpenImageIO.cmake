# OpenImageIO (pixels in and out): linked only into libplanet's module
# planet_oiio.so (libplanet/src/oiio_module.h) and into the tests and
# benchmarks that read images themselves; not needed by the library's users.
#
# Found through its pkg-config file, not its CMake config: Debian 12's
# OpenImageIOTargets.cmake imports the command line tools (/usr/bin/iconvert,
# ...) of openimageio-tools, which pulls Qt5, and fails without them; it also
# names /usr/include/opencv4, which does not exist, and Imath's config warns
# about a Python module that is not installed. The pkg-config files of
# OpenImageIO and Imath give exactly the headers and libraries we use.
include(${CMAKE_CURRENT_LIST_DIR}/PlanetFind.cmake)
planet_find_pkgconfig(OpenImageIO "OpenImageIO;Imath" libopenimageio-dev)
if(TARGET PkgConfig::OpenImageIO AND NOT TARGET planet_openimageio)
  add_library(planet_openimageio INTERFACE)
  # OpenImageIO's headers switch fmt to header-only without exceptions: keep
  # them on, or a bad runtime format string aborts the process.
  target_compile_definitions(planet_openimageio INTERFACE FMT_EXCEPTIONS=1)
  target_link_libraries(planet_openimageio INTERFACE PkgConfig::OpenImageIO)
  add_library(OpenImageIO::OpenImageIO ALIAS planet_openimageio)
endif()
