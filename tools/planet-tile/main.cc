// planet-tile: build, query, serve and analyze cube-map terrain pyramids.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "cli_util.h"

int main(int argc, char** argv) {
  CLI::App app{"planet-tile: planetary terrain on cube maps (libplanet)", "planet-tile"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "planet-tile 0.1.0");
  planet::cli::Runner run;
  planet::cli::AddAnalyzeCommand(app, run);
  planet::cli::AddMapCommand(app, run);
  planet::cli::AddQueryCommand(app, run);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "planet-tile: error: %s\nRun 'planet-tile --help' for usage.\n",
                 e.what());
    return 2;
  }
  try {
    return run();
  } catch (const planet::cli::UsageError& e) {
    std::fprintf(stderr, "planet-tile: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "planet-tile: error: %s\n", e.what());
    return 1;
  }
}
