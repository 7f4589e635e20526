# OpenImageIO (pixels in and out): linked only into libplanet's module
# planet_oiio.so (libplanet/src/oiio_module.h) and into the tests and
# benchmarks that read images themselves; not needed by the library's users.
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
