// Shared plumbing of the planet-tile subcommands.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

#include "planet/mapping.h"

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

/// Adds --method NAME and --param C to `cmd`, storing into the references.
void AddMappingOptions(CLI::App& cmd, std::string& method, std::optional<double>& param);

/// The Mapping that --method/--param name; UsageError when invalid.
Mapping MappingFromOptions(const std::string& method, const std::optional<double>& param);

/// Parses a whole string as a finite double; nullopt otherwise.
std::optional<double> ParseDouble(std::string_view text);

/// `x` printed with 17 significant digits (round-trips a double).
std::string FormatDouble17(double x);

}  // namespace planet::cli
