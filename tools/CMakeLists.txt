# planet-tile: one small file per subcommand, each a thin user of the library.
add_executable(planet-tile
  planet-tile/main.cc
  planet-tile/cli_util.cc
  planet-tile/cmd_analyze.cc
  planet-tile/cmd_map.cc
  planet-tile/cmd_faces.cc
  planet-tile/cmd_query.cc
  planet-tile/cmd_build.cc
  planet-tile/cmd_info.cc
  planet-tile/cmd_verify.cc
  planet-tile/cmd_sample.cc
)
target_link_libraries(planet-tile PRIVATE planet::planet planet_warnings
  CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS planet-tile RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
