# Checks the Debian packages that cpack made (tests/package/PackageTests.cmake):
# their names, Depends (computed from the binaries by dpkg-shlibdeps, plus
# libplanet for the others) and the files each holds.
# cmake -DDEBS=dir -DVERSION=x.y.z -DSOVERSION=x.y -DLIBDIR=lib/... -DVIEWER=ON|OFF -P check_debs.cmake
set(arch_out "")
execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE arch OUTPUT_STRIP_TRAILING_WHITESPACE)
set(failures "")

function(check_deb name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "DEPENDS;FILES;NOT_FILES")
  set(deb ${DEBS}/${name}_${VERSION}_${arch}.deb)
  if(NOT EXISTS ${deb})
    file(GLOB made ${DEBS}/*.deb)
    set(failures "${failures}\n${deb}: not made (made: ${made})" PARENT_SCOPE)
    return()
  endif()
  execute_process(COMMAND dpkg-deb -f ${deb} Package Version Depends OUTPUT_VARIABLE fields)
  execute_process(COMMAND dpkg-deb -c ${deb} OUTPUT_VARIABLE listing)
  message(STATUS "${name}:\n${fields}")
  set(f "")
  foreach(dep IN LISTS arg_DEPENDS)
    if(NOT fields MATCHES "Depends:[^\n]*${dep}")
      string(APPEND f "\n${name}: Depends lacks '${dep}'")
    endif()
  endforeach()
  foreach(file IN LISTS arg_FILES)
    if(NOT listing MATCHES " \\./${file}( |\n)")
      string(APPEND f "\n${name}: lacks ${file}")
    endif()
  endforeach()
  foreach(file IN LISTS arg_NOT_FILES)
    if(listing MATCHES " \\./${file}")
      string(APPEND f "\n${name}: should not hold ${file}")
    endif()
  endforeach()
  set(failures "${failures}${f}" PARENT_SCOPE)
endfunction()

string(REPLACE "." "\\." so "${SOVERSION}")
string(REPLACE "." "\\." v "${VERSION}")
set(lib usr/${LIBDIR})
check_deb(libplanet
  DEPENDS "libc6" "libstdc\\+\\+6" "libgeographiclib" "libtiff6" "libgeotiff5" "libzstd1"
          "libsqlite3-0" "libdeflate0" "libpng16-16" "libjpeg62-turbo" "libopenimageio2\\.4" "libgdal32"
  FILES "${lib}/libplanet\\.so\\.${v}" "${lib}/libplanet\\.so\\.${so} -> libplanet\\.so\\.${v}"
        "${lib}/libplanet/planet_oiio\\.so" "${lib}/libplanet/planet_gdal\\.so"
  NOT_FILES "usr/include" "${lib}/libplanet\\.so " "usr/bin")
check_deb(libplanet-dev
  DEPENDS "libplanet \\(= ${v}\\)"
  FILES "usr/include/planet/version\\.h" "usr/include/planet/pyramid\\.h"
        "${lib}/libplanet\\.so -> libplanet\\.so\\.${so}" "${lib}/pkgconfig/libplanet\\.pc"
        "${lib}/cmake/libplanet/libplanetConfig\\.cmake"
        "${lib}/cmake/libplanet/libplanetConfigVersion\\.cmake"
  NOT_FILES "${lib}/libplanet\\.so\\.${v}")
check_deb(planet-tile
  DEPENDS "libplanet \\(= ${v}\\)" "libc6" "libstdc\\+\\+6"
  FILES "usr/bin/planet-tile"
  NOT_FILES "${lib}/libplanet\\.so" "usr/include")
if(VIEWER)
  check_deb(planet-view
    DEPENDS "libplanet \\(= ${v}\\)" "libegl1" "libopengl0"
    FILES "usr/bin/planet-view")
endif()
if(failures)
  message(FATAL_ERROR "The Debian packages are not right:${failures}")
endif()
message(STATUS "Debian packages in ${DEBS}: names, Depends and files as expected")
