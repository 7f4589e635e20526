# Debian packages with CPack (docs/packaging.md): one package per install
# component, each with Depends computed from its binaries by dpkg-shlibdeps
# plus the packages of this project it needs.
#
#   libplanet      runtime: libplanet.so.<SOVERSION> and the OpenImageIO
#                  module planet_oiio.so
#   libplanet-dev  headers, the .so link, CMake and pkg-config files
#   planet-tile    the command line tool
#   planet-view    the renderer sample (when built)
#
# Made from a shared build installed under /usr, e.g. scripts/make-debs.sh:
#   cmake -S . -B build-deb -DBUILD_SHARED_LIBS=ON -DCMAKE_INSTALL_PREFIX=/usr ...
#   cmake --build build-deb -j2 && cpack --config build-deb/CPackConfig.cmake -G DEB
set(CPACK_PACKAGE_NAME libplanet)
set(CPACK_PACKAGE_VENDOR "libplanet developers")
set(CPACK_PACKAGE_CONTACT "libplanet developers <libplanet@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # <name>_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# planet-tile links libplanet.so from this build: let dpkg-shlibdeps read it
# there; the dependency on the package holding it is the component's below.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${PROJECT_BINARY_DIR}/libplanet)
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY "=")

set(CPACK_COMPONENTS_ALL runtime dev tools)
if(TARGET planet-view)
  list(APPEND CPACK_COMPONENTS_ALL viewer)
endif()
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME libplanet)
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION
  "libplanet: planetary-scale terrain on cube maps (shared library)\n"
  "The library and its OpenImageIO module (read and write JPEG, PNG and other images).")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME libplanet-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_COMPONENT_DEV_DEPENDS runtime)
set(CPACK_COMPONENT_DEV_DESCRIPTION
  "libplanet: development files\n"
  "Headers, CMake package (find_package(libplanet)) and pkg-config file (libplanet.pc).")
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME planet-tile)
set(CPACK_COMPONENT_TOOLS_DEPENDS runtime)
set(CPACK_COMPONENT_TOOLS_DESCRIPTION
  "planet-tile: build, query, serve and analyze cube-map terrain pyramids")
set(CPACK_DEBIAN_VIEWER_PACKAGE_NAME planet-view)
set(CPACK_COMPONENT_VIEWER_DEPENDS runtime)
# Mesa's EGL and GL drivers are loaded by glvnd at run time (llvmpipe where
# there is no GPU): no binary links them, so dpkg-shlibdeps cannot see them.
set(CPACK_DEBIAN_VIEWER_PACKAGE_DEPENDS "libegl-mesa0, libgl1-mesa-dri")
set(CPACK_COMPONENT_VIEWER_DESCRIPTION
  "planet-view: the libplanet renderer sample (OpenGL 4.5, EGL or a GLFW window)")
include(CPack)
