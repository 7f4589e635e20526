// planet-tile: build, query, serve and analyze cube-map terrain pyramids.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "cli_util.h"
#include "planet/version.h"

int main(int argc, char** argv) {
  CLI::App app{"planet-tile: planetary terrain on cube maps (libplanet)", "planet-tile"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("planet-tile ") + planet::LibraryVersion());
  planet::cli::Runner run;
  planet::cli::AddAnalyzeCommand(app, run);
  planet::cli::AddMapCommand(app, run);
  planet::cli::AddFacesCommand(app, run);
  planet::cli::AddQueryCommand(app, run);
  planet::cli::AddBuildCommand(app, run);
  planet::cli::AddMergeCommand(app, run);
  planet::cli::AddAddCommand(app, run);
  planet::cli::AddInfoCommand(app, run);
  planet::cli::AddVerifyCommand(app, run);
  planet::cli::AddSampleCommand(app, run);
  planet::cli::AddServeCommand(app, run);

  // A first word that is neither an option nor a subcommand is a typo of a
  // command: say so (CLI11 alone would only say that one is required).
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* sub : app.get_subcommands({})) {
      known = known || sub->check_name(argv[1]);
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "planet-tile: error: unknown command '%s' (commands: %s)\n", argv[1],
                   names.c_str());
      return 2;
    }
  }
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
    // Often a library error rethrown as a usage error: in the flags' terms.
    std::fprintf(stderr, "planet-tile: error: %s\n", planet::cli::InCliTerms(e.what()).c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "planet-tile: error: %s\n", planet::cli::InCliTerms(e.what()).c_str());
    return 1;
  }
}
