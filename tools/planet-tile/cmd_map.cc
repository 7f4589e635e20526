// planet-tile map: apply a mapping to (u, v) pairs read from standard input.
#include <cstdio>
#include <iostream>
#include <string>

#include "cli_util.h"

namespace planet::cli {
namespace {

struct MapOptions {
  std::string method = kDefaultMappingName;
  std::optional<double> param;
  bool inverse = false;
};

int RunMap(const MapOptions& o) {
  const Mapping mapping = MappingFromOptions(o.method, o.param);
  std::string line;
  long line_number = 0;
  while (std::getline(std::cin, line)) {
    ++line_number;
    // Split into whitespace-separated fields; blank lines are skipped.
    std::string_view fields[3];
    int count = 0;
    std::size_t i = 0;
    while (i < line.size() && count < 3) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      if (i == line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      fields[count++] = std::string_view(line).substr(start, i - start);
    }
    if (count == 0) continue;
    const std::string where = "standard input, line " + std::to_string(line_number);
    if (count != 2) {
      throw UsageError(where + ": expected two numbers 'u v', got '" + line + "'");
    }
    double uv[2];
    for (int k = 0; k < 2; ++k) {
      const std::optional<double> x = ParseDouble(fields[k]);
      if (!x) {
        throw UsageError(where + ": '" + std::string(fields[k]) + "' is not a finite number");
      }
      if (*x < -1 || *x > 1) {
        throw UsageError(where + ": coordinate " + std::string(fields[k]) +
                         " is outside [-1, 1]");
      }
      uv[k] = *x;
    }
    const UV<double> r = o.inverse ? mapping.Inverse(uv[0], uv[1]) : mapping.Forward(uv[0], uv[1]);
    // One write per complete line: a failure later leaves no partial line.
    const std::string out = FormatDouble17(r.u) + " " + FormatDouble17(r.v) + "\n";
    std::fwrite(out.data(), 1, out.size(), stdout);
  }
  return 0;
}

}  // namespace

void AddMapCommand(CLI::App& app, Runner& run) {
  auto opts = std::make_shared<MapOptions>();
  CLI::App* cmd = app.add_subcommand(
      "map",
      "Read 'u v' pairs (one per line) on standard input and write the adjusted "
      "'u' v'' (or, with --inverse, the standard coordinates) with 17 digits");
  AddMappingOptions(*cmd, opts->method, opts->param);
  cmd->add_flag("--inverse", opts->inverse, "Map adjusted (u', v') back to standard (u, v)");
  cmd->callback([&run, opts] { run = [opts] { return RunMap(*opts); }; });
}

}  // namespace planet::cli
