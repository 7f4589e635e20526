#include "cli_util.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace planet::cli {

void AddMappingOptions(CLI::App& cmd, std::string& method, std::optional<double>& param) {
  std::string names;
  for (const auto& info : AllMappingMethods()) {
    if (!names.empty()) names += ", ";
    names += info.name;
  }
  cmd.add_option("--method", method, "Cube mapping method: " + names)
      ->capture_default_str();
  cmd.add_option("--param", param,
                 "Parameter c of the method (default: the method's own)");
}

Mapping MappingFromOptions(const std::string& method, const std::optional<double>& param) {
  try {
    return Mapping::FromName(method, param);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

std::optional<double> ParseDouble(std::string_view text) {
  double x = 0;
  const char* end = text.data() + text.size();
  const char* begin = text.data();
  if (begin != end && *begin == '+') ++begin;  // from_chars rejects a leading '+'
  const auto [ptr, ec] = std::from_chars(begin, end, x);
  if (ec != std::errc() || ptr != end || !std::isfinite(x)) return std::nullopt;
  return x;
}

std::string FormatDouble17(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

}  // namespace planet::cli
