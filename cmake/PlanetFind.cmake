# One way to look up an outside dependency: each lookup names the Debian 12
# package that provides it, so a missing one stops configure with one message
# that says what to install (never deep inside a third-party CMake file).
#
# In libplanet's own build a missing dependency is a FATAL_ERROR. The
# installed libplanetConfig.cmake includes this file with
# PLANET_FIND_IN_PACKAGE_CONFIG set: there a missing dependency makes
# find_package(libplanet) fail with the same message (libplanet_FOUND false,
# libplanet_NOT_FOUND_MESSAGE set), as CMake expects of a package config.
include_guard(GLOBAL)

# planet_dependency_missing(WHAT DEB): report that WHAT (a library) is missing
# and that the Debian package DEB provides it.
macro(planet_dependency_missing what deb)
  string(CONCAT _planet_msg "libplanet needs ${what}, which was not found: install the Debian 12 "
         "package '${deb}' (apt-get install ${deb}, or scripts/install-deps.sh for all of them)")
  if(PLANET_FIND_IN_PACKAGE_CONFIG)
    if(NOT libplanet_NOT_FOUND_MESSAGE)
      set(libplanet_NOT_FOUND_MESSAGE "${_planet_msg}")
    endif()
    set(libplanet_FOUND FALSE)
  else()
    message(FATAL_ERROR "${_planet_msg}")
  endif()
endmacro()

# planet_find_package(NAME DEB [find_package arguments...]): find_package,
# quietly, and the Debian package's name when it is not found.
macro(planet_find_package name deb)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    planet_dependency_missing(${name} ${deb})
  endif()
endmacro()

# planet_find_pkgconfig(PREFIX MODULE DEB): pkg-config MODULE as the imported
# target PkgConfig::PREFIX.
macro(planet_find_pkgconfig prefix module deb)
  if(NOT PKG_CONFIG_FOUND)
    find_package(PkgConfig QUIET)
  endif()
  if(NOT PKG_CONFIG_FOUND)
    planet_dependency_missing(pkg-config pkg-config)
  else()
    pkg_check_modules(${prefix} QUIET IMPORTED_TARGET ${module})
    if(NOT ${prefix}_FOUND)
      planet_dependency_missing("${module} (pkg-config)" ${deb})
    endif()
  endif()
endmacro()
