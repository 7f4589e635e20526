// Shared plumbing of the planet-tile subcommands.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <chrono>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/pyramid.h"
#include "planet/raster.h"

namespace planet::cli {

/// Bad input from the user (options, numbers, standard input): exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A subcommand's body, run after the command line has been parsed. Returns
/// the process exit status; throws UsageError or another std::exception.
using Runner = std::function<int()>;

/// Each subcommand adds itself to `app` and sets `run` when it is chosen.
void AddAnalyzeCommand(CLI::App& app, Runner& run);
void AddMapCommand(CLI::App& app, Runner& run);
void AddQueryCommand(CLI::App& app, Runner& run);

void AddFacesCommand(CLI::App& app, Runner& run);
void AddBuildCommand(CLI::App& app, Runner& run);
void AddMergeCommand(CLI::App& app, Runner& run);
void AddAddCommand(CLI::App& app, Runner& run);
void AddInfoCommand(CLI::App& app, Runner& run);
void AddVerifyCommand(CLI::App& app, Runner& run);
void AddSampleCommand(CLI::App& app, Runner& run);
void AddServeCommand(CLI::App& app, Runner& run);

/// Adds --body NAME (wgs84, sphere, moon, mars, sphere:R, a,b).
void AddBodyOption(CLI::App& cmd, std::string& body);

/// The Body that --body names; UsageError when invalid.
Body BodyFromOption(const std::string& body);

/// How an input raster is read: the options every raster-reading command takes.
struct RasterInputOptions {
  std::string extent;        ///< --extent W,S,E,N
  bool global = false;       ///< --global
  int cache_mb = 512;        ///< --cache-mb
  std::string kind = "auto"; ///< --kind auto|elevation|imagery
  bool no_linear_light = false;  ///< --no-linear-light
};

/// Adds --extent, --global, --cache-mb, --kind and --no-linear-light.
void AddRasterInputOptions(CLI::App& cmd, RasterInputOptions& options);

/// An opened input with the kind of data it holds.
struct OpenedRaster {
  std::unique_ptr<RasterSource> source;
  bool imagery = false;  ///< 8-bit colour (or --kind imagery), else elevation
};

/// The RasterOpenOptions the options say (warnings to stderr). UsageError
/// for inconsistent options.
RasterOpenOptions MakeRasterOpenOptions(const RasterInputOptions& options);

/// The inputs named on a command line: `paths`, then the lines of the file
/// `list` (if not empty; one path per line, blank lines and lines starting
/// with '#' skipped, surrounding spaces trimmed). UsageError naming the
/// list file when it cannot be read or lists nothing, or when there are no
/// inputs at all.
std::vector<std::string> CollectInputs(const std::vector<std::string>& paths,
                                       const std::string& list);

/// `message` (a library error or warning, which names options by their
/// library names: "PyramidBuildOptions::force") in the command line's terms
/// ("--force"). Text that names no option is returned as it is.
std::string InCliTerms(std::string message);

/// Opens `path` as the options say. UsageError for inconsistent options;
/// InputError (exit 1) for a bad file. Warnings go to stderr.
OpenedRaster OpenRasterInput(const std::string& path, const RasterInputOptions& options);

/// Adds --method NAME and --param C to `cmd`, storing into the references.
void AddMappingOptions(CLI::App& cmd, std::string& method, std::optional<double>& param);

/// The Mapping that --method/--param name; UsageError when invalid.
Mapping MappingFromOptions(const std::string& method, const std::optional<double>& param);

/// A build's progress on one terminal line (stderr): tiles resampled and
/// done of all, percent, rate and ETA, at most 10 times a second.
class ProgressLine {
 public:
  /// Shows `p` (always when the build is finished).
  void operator()(const BuildProgress& p);

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_;
};

/// Parses a whole string as a finite double; nullopt otherwise.
std::optional<double> ParseDouble(std::string_view text);

/// `x` printed with 17 significant digits (round-trips a double).
std::string FormatDouble17(double x);

}  // namespace planet::cli
