// planet-tile sample: the value of a pyramid at places (bilinear, seamless
// across tile and face edges).
#include <charconv>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_util.h"
#include "planet/pyramid.h"

namespace planet::cli {
namespace {

struct SampleOptions {
  std::string pyramid;
  std::optional<std::string> lat, lon;
  std::optional<int> level;
  bool json = false;
};

// The shortest text that reads back as `x`.
std::string Shortest(double x) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

double Number(const std::string& what, const std::string& text) {
  const std::optional<double> x = ParseDouble(text);
  if (!x) throw UsageError(what + " '" + text + "' is not a finite number");
  return *x;
}

std::string Format(const TileStore& store, double lat, double lon, const PyramidSample& s,
                   bool json) {
  const bool imagery = store.manifest().kind == "imagery";
  if (json) {
    nlohmann::json j;
    j["lat"] = lat;
    j["lon"] = lon;
    j["tile"] = s.location.tile.ToString();
    j["pixel"] = nlohmann::json::array({s.location.px, s.location.py});
    j["present"] = s.present;
    if (imagery) {
      j["rgba"] = s.valid ? nlohmann::json(std::vector<double>(s.values.begin(), s.values.end()))
                         : nlohmann::json();
    } else {
      j["value"] = s.valid ? nlohmann::json(s.values[0]) : nlohmann::json();
    }
    return j.dump() + "\n";
  }
  std::string out = Shortest(lat) + " " + Shortest(lon);
  if (!s.valid) return out + (s.present ? " nodata\n" : " nodata (no tile)\n");
  char buf[64];
  for (double v : s.values) {
    std::snprintf(buf, sizeof buf, imagery ? " %.2f" : " %.9g", v);
    out += buf;
  }
  return out + "\n";
}

PyramidSample SampleOrUsage(PyramidSampler& sampler, const std::string& what, double lat,
                            double lon, std::optional<int> level) {
  if (lat < -90 || lat > 90) throw UsageError(what + "latitude " + FormatDouble17(lat) +
                                              " is outside [-90, 90] degrees");
  try {
    return sampler.Sample(lat, lon, level);
  } catch (const std::invalid_argument& e) {
    throw UsageError(what + e.what());
  }
}

int RunSample(const SampleOptions& o) {
  if (o.lat.has_value() != o.lon.has_value()) {
    throw UsageError("give --lat and --lon together (or neither, to read 'lat lon' lines from "
                     "standard input)");
  }
  const std::unique_ptr<TileStore> store = TileStore::Open(o.pyramid);
  PyramidSampler sampler(*store, 256);  // up to 256 decoded tiles (68 MB at 258^2 float)
  if (o.lat) {
    const double lat = Number("--lat", *o.lat), lon = Number("--lon", *o.lon);
    const PyramidSample s = SampleOrUsage(sampler, "", lat, lon, o.level);
    const std::string out = Format(*store, lat, lon, s, o.json);
    std::fwrite(out.data(), 1, out.size(), stdout);
    return 0;
  }
  std::string line;
  for (int number = 1; std::getline(std::cin, line); ++number) {
    for (char& c : line) {
      if (c == ',' || c == '\t') c = ' ';
    }
    std::istringstream in(line);
    std::string a, b, extra;
    if (!(in >> a)) continue;  // blank line
    const std::string where = "line " + std::to_string(number) + ": ";
    if (!(in >> b) || (in >> extra)) throw UsageError(where + "expected 'lat lon', got '" + line + "'");
    const double lat = Number(where + "latitude", a), lon = Number(where + "longitude", b);
    const std::string out =
        Format(*store, lat, lon, SampleOrUsage(sampler, where, lat, lon, o.level), o.json);
    std::fwrite(out.data(), 1, out.size(), stdout);
  }
  return 0;
}

}  // namespace

void AddSampleCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<SampleOptions>();
  CLI::App* cmd = app.add_subcommand(
      "sample",
      "Print a pyramid's value at a place (bilinear within the tile, seamless across tile "
      "and face edges); without --lat/--lon, read 'lat lon' lines from standard input. "
      "Elevation: the value in its units; imagery: R G B (8-bit codes, interpolated in linear "
      "light) and alpha 0..255. 'nodata' where there is none.");
  cmd->add_option("--pyramid", o->pyramid, "Pyramid directory or archive")->required();
  cmd->add_option("--lat", o->lat, "Geodetic latitude, degrees, in [-90, 90]")
      ->type_name("DEGREES");
  cmd->add_option("--lon", o->lon, "Longitude, degrees (any finite value, wrapped)")
      ->type_name("DEGREES");
  cmd->add_option("--level", o->level, "Level to read (default: the deepest)")->type_name("L");
  cmd->add_flag("--json", o->json,
                "One JSON object per place: lat, lon, tile, pixel, present, value (elevation, "
                "null for no data) or rgba (imagery)");
  cmd->callback([&run, o] { run = [o] { return RunSample(*o); }; });
}

}  // namespace planet::cli
