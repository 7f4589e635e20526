#include "cli_util.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace planet::cli {

std::string InCliTerms(std::string message) {
  // Longer phrases first: a phrase's words may hold a shorter one.
  static const std::pair<std::string_view, std::string_view> kTerms[] = {
      {"RasterOpenOptions::extent (W, S, E, N degrees; -180, -90, 180, 90 if it covers the whole "
       "planet)",
       "--extent W,S,E,N (degrees), or --global if it covers the whole planet"},
      {"RasterOpenOptions::extent", "--extent"},
      {"MosaicOptions::geoid_path", "--geoid GRID.tif"},
      {"PyramidBuildOptions::layout.tile_size", "--tile-size"},
      {"PyramidBuildOptions::layout.border", "--border"},
      {"PyramidBuildOptions::max_level", "--max-level"},
      {"PyramidBuildOptions::elevation_type", "--data-type"},
      {"PyramidBuildOptions::encoding", "--tile-format"},
      {"PyramidBuildOptions::scale", "--scale"},
      {"PyramidBuildOptions::threads", "-j"},
      {"PyramidBuildOptions::force", "--force"},
      {"PyramidBuildOptions::resume", "--resume"},
      {"PyramidBuildOptions::partition", "--partition"},
      {"PyramidBuildOptions::imagery", "--kind imagery"},
      {"PyramidMergeOptions::partitions", "--partitions"},
      {"PyramidMergeOptions::force", "--force"},
      {"PyramidMergeOptions::threads", "-j"},
  };
  for (const auto& [library, cli] : kTerms) {
    for (std::size_t at = message.find(library); at != std::string::npos;
         at = message.find(library, at + cli.size())) {
      message.replace(at, library.size(), cli);
    }
  }
  // ParsePartition's messages start with the text it was given.
  if (message.rfind("partition '", 0) == 0) message.insert(0, "--");
  return message;
}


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

void AddBodyOption(CLI::App& cmd, std::string& body) {
  cmd.add_option("--body", body,
                 "Planet body: wgs84, sphere, moon, mars, sphere:R or a,b (metres)")
      ->capture_default_str();
}

Body BodyFromOption(const std::string& body) {
  try {
    return Body::Parse(body);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

void AddRasterInputOptions(CLI::App& cmd, RasterInputOptions& o) {
  cmd.add_option("--extent", o.extent,
                 "W,S,E,N in degrees, for an image without georeferencing");
  cmd.add_flag("--global", o.global, "The image covers the whole planet (-180,-90,180,90)");
  cmd.add_option("--cache-mb", o.cache_mb, "Input block cache, MiB")->capture_default_str();
  cmd.add_option("--kind", o.kind, "auto, elevation or imagery (auto: 8-bit RGB(A) is imagery)")
      ->capture_default_str();
  cmd.add_flag("--no-linear-light", o.no_linear_light,
               "Filter imagery's 8-bit sRGB codes as they are, not in linear light");
}

RasterOpenOptions MakeRasterOpenOptions(const RasterInputOptions& o) {
  RasterOpenOptions ro;
  if (o.global && !o.extent.empty()) throw UsageError("give --extent or --global, not both");
  if (o.global) ro.extent = Extent{};
  if (!o.extent.empty()) {
    try {
      ro.extent = Extent::Parse(o.extent);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--extent: ") + e.what());
    }
  }
  if (o.cache_mb < 1 || o.cache_mb > (1 << 20)) {
    throw UsageError("--cache-mb must lie in [1, 1048576], got " + std::to_string(o.cache_mb));
  }
  ro.cache_bytes = static_cast<std::size_t>(o.cache_mb) << 20;
  if (o.kind == "imagery") {
    ro.imagery = true;
  } else if (o.kind == "elevation") {
    ro.imagery = false;
  } else if (o.kind != "auto") {
    throw UsageError("--kind must be auto, elevation or imagery, got '" + o.kind + "'");
  }
  ro.warn = [](const std::string& w) {
    std::fprintf(stderr, "planet-tile: warning: %s\n", InCliTerms(w).c_str());
  };
  ro.linear_light = !o.no_linear_light;
  return ro;
}

OpenedRaster OpenRasterInput(const std::string& path, const RasterInputOptions& o) {
  const RasterOpenOptions ro = MakeRasterOpenOptions(o);
  OpenedRaster r;
  r.source = RasterSource::Open(path, ro);
  r.imagery = r.source->spec().imagery;
  return r;
}

std::vector<std::string> CollectInputs(const std::vector<std::string>& paths,
                                       const std::string& list) {
  std::vector<std::string> out = paths;
  if (!list.empty()) {
    std::ifstream in(list);
    if (!in) throw UsageError("--inputs: cannot read the list file '" + list + "'");
    std::size_t listed = 0;
    for (std::string line; std::getline(in, line);) {
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#') continue;
      const auto last = line.find_last_not_of(" \t\r");
      out.push_back(line.substr(first, last - first + 1));
      ++listed;
    }
    if (listed == 0) throw UsageError("--inputs: the list file '" + list + "' lists no inputs");
  }
  if (out.empty()) throw UsageError("no inputs: give input files or --inputs LIST");
  return out;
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

void ProgressLine::operator()(const BuildProgress& p) {
  const auto now = std::chrono::steady_clock::now();
  const bool finished = p.done == p.total;
  if (!finished && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  const double s = std::chrono::duration<double>(now - start_).count();
  const double rate = s > 0 ? (p.done - p.skipped) / s : 0;
  const double f = p.fraction();
  const double eta = f > 0 ? s * (1 - f) / f : 0;
  std::fprintf(stderr,
               "\rresampled %llu/%llu, tiles %llu/%llu (%.0f%%)  %.1f tiles/s  ETA %.0f s   ",
               static_cast<unsigned long long>(p.resampled),
               static_cast<unsigned long long>(p.to_resample),
               static_cast<unsigned long long>(p.done), static_cast<unsigned long long>(p.total),
               100.0 * f, rate, eta);
  if (finished) std::fprintf(stderr, "\n");
}

}  // namespace planet::cli
