# Every outside dependency is a Debian 12 package (see scripts/install-deps.sh),
# looked up through PlanetFind.cmake so that a missing one names its package.
# Facts about each are in ../shared/design/dependencies.md.
include(${CMAKE_CURRENT_LIST_DIR}/PlanetFind.cmake)
planet_find_package(PkgConfig pkg-config)
planet_find_package(Threads libc6-dev)
include(${CMAKE_CURRENT_LIST_DIR}/PlanetLinkDependencies.cmake)
if(PLANET_WITH_OPENIMAGEIO)
  include(${CMAKE_CURRENT_LIST_DIR}/PlanetOpenImageIO.cmake)
endif()
if(PLANET_WITH_GDAL)
  # Debian 12's libgdal-dev (3.6) ships a CMake config: GDAL::GDAL.
  planet_find_package(GDAL libgdal-dev 3.6 CONFIG)
endif()

# nlohmann_json: header-only, used inside the library (manifests) too.
planet_find_package(nlohmann_json nlohmann-json3-dev 3 CONFIG)
# Boost.Beast and Boost.Asio (header-only): the library's HTTP tile source
# (tile_source.h) and `planet-tile serve`.
planet_find_package(Boost libboost-dev 1.74)
if(PLANET_BUILD_TOOLS OR PLANET_BUILD_TESTS)
  planet_find_package(CLI11 libcli11-dev CONFIG)
endif()
if(PLANET_BUILD_TESTS)
  planet_find_package(GTest libgtest-dev CONFIG)
endif()
if(PLANET_BUILD_BENCH)
  planet_find_package(benchmark libbenchmark-dev CONFIG)
  # S2 is a benchmark-only comparison; libs2-dev ships no CMake config.
  find_path(S2_INCLUDE_DIR s2/s2cell_id.h)
  find_library(S2_LIBRARY s2)
  if(NOT S2_INCLUDE_DIR OR NOT S2_LIBRARY)
    planet_dependency_missing("S2 geometry (benchmarks only; PLANET_BUILD_BENCH=OFF skips them)" libs2-dev)
  endif()
endif()
if(PLANET_BUILD_VIEWER)
  # samples/planet-view: GLM, GLFW for the window (optional). Its tiles come
  # through the library's streamer (HTTP included).
  planet_find_package(glm libglm-dev CONFIG)
  find_package(glfw3 3.3 CONFIG QUIET)
endif()
