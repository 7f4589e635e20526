cmake_minimum_required(VERSION 3.25)
project(libplanet VERSION 0.2.0
        DESCRIPTION "Planetary-scale terrain on cube maps"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PLANET_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PLANET_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(PLANET_BUILD_TOOLS "Build the planet-tile command line tool" ON)
# Image files other than TIFF (JPEG, PNG, ... in; faces images out) go
# through OpenImageIO in a module the library loads on first use. A
# library-only build may leave it out: then such files are refused with a
# message saying so, and GeoTIFF inputs and every read of pyramids work.
option(PLANET_WITH_OPENIMAGEIO "Read image formats other than TIFF, JPEG and PNG, write PNG images (OpenImageIO)" ON)
if(NOT PLANET_WITH_OPENIMAGEIO AND (PLANET_BUILD_TESTS OR PLANET_BUILD_BENCH OR PLANET_BUILD_VIEWER))
  message(FATAL_ERROR "PLANET_WITH_OPENIMAGEIO=OFF is for builds of the library and planet-tile "
          "only: the tests, benchmarks and planet-view need OpenImageIO (add "
          "-DPLANET_BUILD_TESTS=OFF -DPLANET_BUILD_BENCH=OFF -DPLANET_BUILD_VIEWER=OFF)")
endif()
# Rasters in formats other than TIFF, JPEG and PNG (VRT, HGT, NetCDF, GRD,
# JPEG 2000, ...) go through GDAL in a module the library loads on first
# use; left out, they go to OpenImageIO (which reads their pixels but not
# their georeferencing) or are refused.
option(PLANET_WITH_GDAL "Read rasters of every format GDAL reads (GDAL, in a module)" ON)
# Reliability builds (docs/reliability.md): sanitizers for every target of
# the project, and the libFuzzer targets of fuzz/ (clang only).
set(PLANET_SANITIZE "" CACHE STRING
    "Sanitizers for all of the project's code, e.g. address,undefined (empty: none)")
option(PLANET_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
# The renderer sample needs OpenGL and EGL (glvnd): on where they are found.
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL COMPONENTS OpenGL EGL)
if(OpenGL_OpenGL_FOUND AND OpenGL_EGL_FOUND)
  set(planet_viewer_default ON)
else()
  set(planet_viewer_default OFF)
endif()
option(PLANET_BUILD_VIEWER "Build samples/planet-view, the renderer (needs OpenGL and EGL)"
       ${planet_viewer_default})

include(GNUInstallDirs)
include(cmake/PlanetSanitizers.cmake)
include(cmake/PlanetDependencies.cmake)

# Warnings for the project's own code only (not for imported targets).
add_library(planet_warnings INTERFACE)
target_compile_options(planet_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)

add_subdirectory(libplanet)
if(PLANET_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(PLANET_BUILD_VIEWER)
  if(NOT (OpenGL_OpenGL_FOUND AND OpenGL_EGL_FOUND))
    message(FATAL_ERROR "PLANET_BUILD_VIEWER needs OpenGL and EGL (libopengl-dev, libegl-dev)")
  endif()
  add_subdirectory(samples)
endif()
if(PLANET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PLANET_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PLANET_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
include(cmake/PlanetPackaging.cmake)
