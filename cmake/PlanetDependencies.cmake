# Every outside dependency is a Debian 12 package (see scripts/install-deps.sh).
# Facts about each are in ../shared/design/dependencies.md.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(GeographicLib REQUIRED IMPORTED_TARGET geographiclib)
include(${CMAKE_CURRENT_LIST_DIR}/PlanetImageDependencies.cmake)
include(${CMAKE_CURRENT_LIST_DIR}/PlanetOpenImageIO.cmake)

# nlohmann_json: header-only, used inside the library (manifests) too.
find_package(nlohmann_json 3 CONFIG REQUIRED)
if(PLANET_BUILD_TOOLS OR PLANET_BUILD_TESTS)
  find_package(CLI11 CONFIG REQUIRED)
  # Boost.Beast and Boost.Asio (header-only) for `planet-tile serve`.
  find_package(Boost 1.74 REQUIRED)
endif()
if(PLANET_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
endif()
if(PLANET_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  # S2 is a benchmark-only comparison; libs2-dev ships no CMake config.
  find_path(S2_INCLUDE_DIR s2/s2cell_id.h)
  find_library(S2_LIBRARY s2)
endif()
if(PLANET_BUILD_VIEWER)
  # samples/planet-view: GLM, the HTTP tile client (cpp-httplib is a compiled
  # library: its .pc file's defines must be used), GLFW for the window (optional).
  find_package(glm CONFIG REQUIRED)
  pkg_check_modules(cpp_httplib REQUIRED IMPORTED_TARGET cpp-httplib)
  find_package(glfw3 3.3 CONFIG QUIET)
endif()
