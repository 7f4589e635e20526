# The HTTP server behind `planet-tile serve` (docs/server.md): request
# parsing and routing (no I/O) and the Boost.Beast network layer. A library of
# its own so that tests and fuzzers link the same code.
add_library(planet_server STATIC
  planet-tile/server/http_util.cc
  planet-tile/server/generations.cc
  planet-tile/server/tile_service.cc
  planet-tile/server/http_server.cc
)
target_include_directories(planet_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/planet-tile/server)
target_link_libraries(planet_server PUBLIC planet::planet Boost::headers Threads::Threads
  PRIVATE planet_warnings nlohmann_json::nlohmann_json PkgConfig::libdeflate)

# planet-tile: one small file per subcommand, each a thin user of the library.
add_executable(planet-tile
  planet-tile/main.cc
  planet-tile/cli_util.cc
  planet-tile/cmd_analyze.cc
  planet-tile/cmd_map.cc
  planet-tile/cmd_faces.cc
  planet-tile/cmd_query.cc
  planet-tile/cmd_build.cc
  planet-tile/cmd_merge.cc
  planet-tile/cmd_add.cc
  planet-tile/cmd_info.cc
  planet-tile/cmd_verify.cc
  planet-tile/cmd_sample.cc
  planet-tile/cmd_serve.cc
)
target_link_libraries(planet-tile PRIVATE planet::planet planet_server planet_warnings
  CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS planet-tile RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
