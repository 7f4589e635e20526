# libplanet installed, as a terrain engine uses it (docs/packaging.md).
#
# The build's own libplanet (static unless BUILD_SHARED_LIBS) is installed
# into a prefix; a second build of the library of the other kind is made,
# installed into its own prefix, and for each of the two a consumer
# (tests/consumer) is configured with find_package(libplanet) and built with
# pkg-config, against the installed tree only, and run. The shared build also
# makes the Debian packages (cpack -G DEB), whose fields and files are
# checked. The second build costs a library build: these tests carry the
# label "package_variant", and the sanitizer pass skips them.
get_target_property(planet_kind planet TYPE)
set(pkg_dir ${CMAKE_CURRENT_BINARY_DIR}/package)
set(consumer_src ${CMAKE_CURRENT_SOURCE_DIR}/consumer)
set(etopo5 ${PROJECT_SOURCE_DIR}/data/etopo5.tif)
set(marble ${PROJECT_SOURCE_DIR}/data/marble_bluemarble.jpg)
set(raster_lines "raster 4320 x 2161\nraster 2700 x 1350\n")
set(consumer_output
    "^algebraic\\(0.87\\) [^\n]*\nlibplanet ${PROJECT_VERSION}\n${raster_lines}$")

# planet_consumer_tests(KIND PREFIX LIBDIR FIXTURE [LABEL label]): the
# consumer tests of the libplanet installed in PREFIX (libraries in
# PREFIX/LIBDIR) by the fixture FIXTURE.
function(planet_consumer_tests kind prefix libdir_name fixture)
  cmake_parse_arguments(PARSE_ARGV 4 arg "" "LABEL" "")
  set(build ${pkg_dir}/consumer-${kind})
  set(libdir ${prefix}/${libdir_name})
  add_test(NAME package.${kind}.find_package
    COMMAND ${CMAKE_COMMAND} -S ${consumer_src} -B ${build} -DCMAKE_PREFIX_PATH=${prefix}
            -DCMAKE_BUILD_TYPE=Release
            # An instrumented libplanet links only into code built alike.
            -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
            "-DCMAKE_CXX_FLAGS=${PLANET_SANITIZER_FLAGS_STRING}"
            "-DCMAKE_EXE_LINKER_FLAGS=${PLANET_SANITIZER_FLAGS_STRING}")
  # A consumer's configure prints no warning of ours or of a dependency's.
  set_tests_properties(package.${kind}.find_package PROPERTIES
    FIXTURES_REQUIRED ${fixture} FIXTURES_SETUP consumer_${kind}_configured
    FAIL_REGULAR_EXPRESSION "CMake (Warning|Error)")
  add_test(NAME package.${kind}.build COMMAND ${CMAKE_COMMAND} --build ${build})
  set_tests_properties(package.${kind}.build PROPERTIES
    FIXTURES_REQUIRED consumer_${kind}_configured FIXTURES_SETUP consumer_${kind}_built)
  add_test(NAME package.${kind}.run COMMAND ${build}/consumer ${etopo5} ${marble})
  set(env "")
  if(kind STREQUAL "static")
    # A static libplanet finds its module from the executable's place, which
    # a test's is not: point at the installed one (not the build tree's).
    set(env "PLANET_OIIO_MODULE=${libdir}/libplanet/planet_oiio.so")
  endif()
  set_tests_properties(package.${kind}.run PROPERTIES FIXTURES_REQUIRED consumer_${kind}_built
    PASS_REGULAR_EXPRESSION "${consumer_output}" ENVIRONMENT "${env}")
  # pkg-config: the same program compiled by hand with libplanet.pc's flags.
  if(kind STREQUAL "static")
    set(static_flag --static)
  endif()
  add_test(NAME package.${kind}.pkg_config
    COMMAND sh -c "set -e; flags=$(pkg-config ${static_flag} --cflags --libs libplanet); \
${CMAKE_CXX_COMPILER} -std=c++20 ${PLANET_SANITIZER_FLAGS_STRING} ${consumer_src}/main.cc $flags \
-o ${build}/consumer-pc && ${build}/consumer-pc ${etopo5} ${marble}")
  set_tests_properties(package.${kind}.pkg_config PROPERTIES FIXTURES_REQUIRED ${fixture}
    PASS_REGULAR_EXPRESSION "${consumer_output}"
    ENVIRONMENT "PKG_CONFIG_PATH=${libdir}/pkgconfig;LD_LIBRARY_PATH=${libdir};${env}")
  set(tests package.${kind}.find_package package.${kind}.build package.${kind}.run
      package.${kind}.pkg_config)
  if(kind STREQUAL "shared")
    # A shared libplanet hides its private libraries: the consumer needs
    # libplanet alone (and the C++ runtime).
    add_test(NAME package.shared.needed COMMAND readelf -d ${build}/consumer)
    set_tests_properties(package.shared.needed PROPERTIES FIXTURES_REQUIRED consumer_${kind}_built
      PASS_REGULAR_EXPRESSION "NEEDED[^\n]*libplanet\\.so\\.${PLANET_SOVERSION}\\]"
      FAIL_REGULAR_EXPRESSION "tiff|Geographic|sqlite|zstd|png|deflate|OpenImageIO")
    list(APPEND tests package.shared.needed)
  endif()
  if(arg_LABEL)
    set_tests_properties(${tests} PROPERTIES LABELS ${arg_LABEL})
  endif()
endfunction()

# This build's libplanet.
if(planet_kind STREQUAL "STATIC_LIBRARY")
  set(own_kind static)
  set(other_kind shared)
  set(other_shared ON)
else()
  set(own_kind shared)
  set(other_kind static)
  set(other_shared OFF)
endif()
set(own_prefix ${pkg_dir}/prefix-${own_kind})
add_test(NAME package.${own_kind}.install
  COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${own_prefix})
set_tests_properties(package.${own_kind}.install PROPERTIES FIXTURES_SETUP planet_installed_${own_kind})
planet_consumer_tests(${own_kind} ${own_prefix} ${CMAKE_INSTALL_LIBDIR} planet_installed_${own_kind})

# The other kind, built from the same sources: the library alone, plus the
# tools and the viewer when it is the shared build that the packages come from.
set(other_build ${pkg_dir}/build-${other_kind})
set(other_prefix ${pkg_dir}/prefix-${other_kind})
set(other_parts -DPLANET_BUILD_TESTS=OFF -DPLANET_BUILD_BENCH=OFF)
if(other_shared)
  # Under /usr, as Debian installs: libraries in the multiarch directory.
  if(CMAKE_LIBRARY_ARCHITECTURE)
    set(other_libdir lib/${CMAKE_LIBRARY_ARCHITECTURE})
  else()
    set(other_libdir lib)
  endif()
  list(APPEND other_parts -DPLANET_BUILD_TOOLS=ON -DPLANET_BUILD_VIEWER=${PLANET_BUILD_VIEWER}
       -DCMAKE_INSTALL_PREFIX=/usr)
else()
  set(other_libdir ${CMAKE_INSTALL_LIBDIR})
  list(APPEND other_parts -DPLANET_BUILD_TOOLS=OFF -DPLANET_BUILD_VIEWER=OFF)
endif()
list(APPEND other_parts -DCMAKE_INSTALL_LIBDIR=${other_libdir})
add_test(NAME package.${other_kind}.configure_library
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR} -B ${other_build} -G ${CMAKE_GENERATOR}
          -DBUILD_SHARED_LIBS=${other_shared} ${other_parts} -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
          -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} "-DPLANET_SANITIZE=${PLANET_SANITIZE}")
set_tests_properties(package.${other_kind}.configure_library PROPERTIES
  FIXTURES_SETUP planet_${other_kind}_configured FAIL_REGULAR_EXPRESSION "CMake (Warning|Error)")
add_test(NAME package.${other_kind}.build_library
  COMMAND ${CMAKE_COMMAND} --build ${other_build} -j2)
add_test(NAME package.${other_kind}.install
  COMMAND ${CMAKE_COMMAND} --install ${other_build} --prefix ${other_prefix})
set_tests_properties(package.${other_kind}.build_library PROPERTIES TIMEOUT 1800
  FIXTURES_REQUIRED planet_${other_kind}_configured FIXTURES_SETUP planet_${other_kind}_built)
set_tests_properties(package.${other_kind}.install PROPERTIES
  FIXTURES_REQUIRED planet_${other_kind}_built FIXTURES_SETUP planet_installed_${other_kind})
set_tests_properties(package.${other_kind}.configure_library package.${other_kind}.build_library
  package.${other_kind}.install PROPERTIES LABELS package_variant)
planet_consumer_tests(${other_kind} ${other_prefix} ${other_libdir}
  planet_installed_${other_kind} LABEL package_variant)

# The library and planet-tile without OpenImageIO (docs/library.md,
# "Building the library alone"): configures without a warning, builds,
# reads GeoTIFFs and refuses other images with one message.
set(bare_build ${pkg_dir}/build-without-oiio)
add_test(NAME package.without_oiio.configure
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR} -B ${bare_build} -G ${CMAKE_GENERATOR}
          -DPLANET_WITH_OPENIMAGEIO=OFF -DPLANET_WITH_GDAL=OFF -DPLANET_BUILD_TESTS=OFF -DPLANET_BUILD_BENCH=OFF
          -DPLANET_BUILD_VIEWER=OFF -DPLANET_BUILD_TOOLS=ON -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
          -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
set_tests_properties(package.without_oiio.configure PROPERTIES
  FIXTURES_SETUP planet_without_oiio_configured FAIL_REGULAR_EXPRESSION "CMake (Warning|Error)")
add_test(NAME package.without_oiio.build
  COMMAND ${CMAKE_COMMAND} --build ${bare_build} -j2 --target planet-tile)
set_tests_properties(package.without_oiio.build PROPERTIES TIMEOUT 1800
  FIXTURES_REQUIRED planet_without_oiio_configured FIXTURES_SETUP planet_without_oiio_built)
add_test(NAME package.without_oiio.reads_geotiff_only
  COMMAND ${CMAKE_COMMAND} -DTOOL=${bare_build}/tools/planet-tile -DETOPO5=${etopo5}
          -DMARBLE=${marble} -DWORK=${pkg_dir}/without-oiio-run
          -P ${CMAKE_CURRENT_SOURCE_DIR}/package/check_without_oiio.cmake)
set_tests_properties(package.without_oiio.reads_geotiff_only PROPERTIES
  FIXTURES_REQUIRED planet_without_oiio_built)
set_tests_properties(package.without_oiio.configure package.without_oiio.build
  package.without_oiio.reads_geotiff_only PROPERTIES LABELS package_variant)

# The Debian packages, from the shared build installed under /usr.
if(other_shared)
  set(debs ${pkg_dir}/debs)
  add_test(NAME package.deb.cpack
    COMMAND ${CMAKE_COMMAND} -E chdir ${other_build} cpack -G DEB -B ${debs})
  set_tests_properties(package.deb.cpack PROPERTIES
    FIXTURES_REQUIRED planet_shared_built FIXTURES_SETUP planet_debs)
  add_test(NAME package.deb.contents
    COMMAND ${CMAKE_COMMAND} -DDEBS=${debs} -DVERSION=${PROJECT_VERSION}
            -DSOVERSION=${PLANET_SOVERSION} -DLIBDIR=${other_libdir}
            -DVIEWER=${PLANET_BUILD_VIEWER}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/package/check_debs.cmake)
  set_tests_properties(package.deb.contents PROPERTIES FIXTURES_REQUIRED planet_debs)
  set_tests_properties(package.deb.cpack package.deb.contents PROPERTIES LABELS package_variant)
else()
  message(STATUS "libplanet is shared here: package.deb.* need the shared build of "
                 "scripts/make-debs.sh (docs/packaging.md)")
endif()

# A missing dependency stops configure with one message naming the Debian
# package: in libplanet's own build (a CMake package and a pkg-config module
# made unfindable) and in a consumer of the static package.
set(expect_missing ${CMAKE_CURRENT_SOURCE_DIR}/package/expect_missing_dependency.cmake)
add_test(NAME configure.missing_cmake_package
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DBINARY=${pkg_dir}/missing-zstd
          -DEXPECT=libzstd-dev "-DARGS=-DCMAKE_DISABLE_FIND_PACKAGE_zstd=ON" -P ${expect_missing})
add_test(NAME configure.missing_pkg_config_module
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DBINARY=${pkg_dir}/missing-pc
          -DEXPECT=libgeographiclib-dev -DENV=PKG_CONFIG_LIBDIR=${pkg_dir}/no-such-dir
          -P ${expect_missing})
if(own_kind STREQUAL "static")
  add_test(NAME package.static.missing_dependency
    COMMAND ${CMAKE_COMMAND} -DSOURCE=${consumer_src} -DBINARY=${pkg_dir}/consumer-missing
            -DEXPECT=libzstd-dev
            "-DARGS=-DCMAKE_PREFIX_PATH=${own_prefix};-DCMAKE_DISABLE_FIND_PACKAGE_zstd=ON"
            -P ${expect_missing})
  set_tests_properties(package.static.missing_dependency PROPERTIES
    FIXTURES_REQUIRED planet_installed_static)
endif()

# The package version file refuses another minor version (0.x: the API may
# change between them).
foreach(want 0.1 0.3 1.0)
  add_test(NAME package.${own_kind}.refuses_version_${want}
    COMMAND ${CMAKE_COMMAND} -S ${consumer_src} -B ${pkg_dir}/consumer-want-${want}
            -DCMAKE_PREFIX_PATH=${own_prefix} -DPLANET_WANT_VERSION=${want})
  set_tests_properties(package.${own_kind}.refuses_version_${want} PROPERTIES
    FIXTURES_REQUIRED planet_installed_${own_kind}
    PASS_REGULAR_EXPRESSION "compatible with requested version \"${want}\".*version: ${PROJECT_VERSION}")
endforeach()
