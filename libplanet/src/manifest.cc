// The pyramid manifest (docs/formats.md, "Manifest"): its JSON text, written
// with a fixed key order and read back with every field checked.
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "planet/store.h"

namespace planet {
namespace {

using ordered_json = nlohmann::ordered_json;

constexpr const char* kConventions =
    "libplanet coordinate chain version 1 (docs/formats.md, 'Conventions'; coords.h): faces "
    "0..5 = +X,-X,+Y,-Y,+Z,-Z; tile x right, y down (y = 0 top row); stored pixel (i, j) "
    "covers [i, i+1) x [j, j+1), px = (s 2^L - x) N + B, py = (t 2^L - y) N + B";

double JsonNumberOrNaN(const nlohmann::json& j) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

ordered_json NumberOrNull(double x) { return std::isfinite(x) ? ordered_json(x) : ordered_json(); }

}  // namespace

Body PyramidManifest::GetBody() const {
  try {
    return Body::Parse(body);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("manifest: body: ") + e.what());
  }
}

Mapping PyramidManifest::GetMapping() const {
  try {
    return Mapping::FromName(mapping, mapping_param);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("manifest: mapping: ") + e.what());
  }
}

std::uint64_t PyramidManifest::total_tiles() const {
  std::uint64_t n = 0;
  for (const LevelInfo& l : levels) n += l.tiles;
  return n;
}

std::string PyramidManifest::ToJson() const {
  ordered_json j;
  j["format"] = "planet-pyramid";
  // Written as the version this library writes: a pyramid it adds tiles to
  // may hold tiles that only the current version allows.
  j["format_version"] = kPyramidFormatVersion;
  j["conventions"] = kConventions;
  j["body"] = body;
  j["mapping"] = {{"method", mapping},
                  {"param", mapping_param ? ordered_json(*mapping_param) : ordered_json()}};
  j["tile_size"] = format.layout.tile_size;
  j["border"] = format.layout.border;
  j["min_level"] = min_level;
  j["max_level"] = max_level;
  j["kind"] = kind;
  j["data_type"] = TileDataTypeName(format.type);
  j["encoding"] = TileEncodingName(format.encoding);
  j["tile_extension"] = format.extension();
  j["scale"] = format.scale;
  j["offset"] = format.offset;
  j["srgb"] = srgb;
  j["nodata"] = format.type == TileDataType::kRgba8   ? "alpha 0"
                : format.type == TileDataType::kInt16 ? "code -32768"
                                                      : "NaN";
  j["value_range"] = kind == "elevation"
                         ? ordered_json::array({NumberOrNull(value_min), NumberOrNull(value_max)})
                         : ordered_json();
  j["coverage"] = {{"global", global},
                   {"west", west},
                   {"south", south},
                   {"east", east},
                   {"north", north}};
  ordered_json lv = ordered_json::array();
  for (const LevelInfo& l : levels) lv.push_back({{"level", l.level}, {"tiles", l.tiles}});
  j["levels"] = lv;
  j["tile_count"] = total_tiles();
  j["input"] = {{"name", input_name}, {"size", input_size}, {"crc32", input_crc32}};
  if (!inputs.empty()) {
    ordered_json in = ordered_json::array();
    for (const ManifestInput& i : inputs) {
      in.push_back({{"order", i.order},
                    {"path", i.path},
                    {"size", i.size},
                    {"crc32", i.crc32},
                    {"vertical", i.vertical},
                    {"coverage",
                     {{"global", i.global},
                      {"west", i.west},
                      {"south", i.south},
                      {"east", i.east},
                      {"north", i.north}}}});
    }
    j["inputs"] = in;
    j["vertical"] = {{"datum", vertical},
                     {"geoid", geoid_path.empty()
                                   ? ordered_json()
                                   : ordered_json{{"path", geoid_path},
                                                  {"size", geoid_size},
                                                  {"crc32", geoid_crc32}}}};
  }
  j["build"] = ordered_json::parse(build_options);
  return j.dump(2) + "\n";
}

namespace {

// An integer field in [lo, hi]. nlohmann's get<int>() would convert a float
// (1e300: undefined behaviour) or wrap a large integer; a manifest's
// integers are checked instead.
std::int64_t IntegerIn(const nlohmann::json& j, const std::string& what, const char* name,
                       std::int64_t lo, std::int64_t hi) {
  bool ok = false;
  std::int64_t v = 0;
  if (j.is_number_unsigned()) {
    const std::uint64_t u = j.get<std::uint64_t>();
    ok = hi >= 0 && u <= static_cast<std::uint64_t>(hi);
    v = ok ? static_cast<std::int64_t>(u) : 0;
  } else if (j.is_number_integer()) {
    v = j.get<std::int64_t>();
    ok = v <= hi;
  }
  if (!ok || v < lo) {
    throw InputError(what + ": " + name + " must be an integer in " + std::to_string(lo) + ".." +
                     std::to_string(hi) + ", got " + j.dump().substr(0, 40));
  }
  return v;
}

}  // namespace

PyramidManifest PyramidManifest::FromJson(std::string_view text, const std::string& what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + ": not valid JSON (" + e.what() + ")");
  }
  PyramidManifest m;
  try {
    if (j.value("format", "") != "planet-pyramid") {
      throw InputError(what + ": not a planet-pyramid manifest");
    }
    m.format_version = static_cast<int>(
        IntegerIn(j.at("format_version"), what, "format_version", 0, 1 << 30));
    if (m.format_version < kOldestPyramidFormatVersion || m.format_version > kPyramidFormatVersion) {
      throw InputError(what + ": format version " + std::to_string(m.format_version) +
                       " is not supported (this library reads versions " +
                       std::to_string(kOldestPyramidFormatVersion) + " to " +
                       std::to_string(kPyramidFormatVersion) + ")");
    }
    m.body = j.at("body").get<std::string>();
    m.mapping = j.at("mapping").at("method").get<std::string>();
    if (!j.at("mapping").at("param").is_null()) m.mapping_param = j["mapping"]["param"].get<double>();
    // The sizes libplanet writes (PyramidBuildOptions::Validate); anything
    // else is refused before a reader sizes buffers by it.
    m.format.layout.tile_size =
        static_cast<int>(IntegerIn(j.at("tile_size"), what, "tile_size", 64, 1024));
    if ((m.format.layout.tile_size & (m.format.layout.tile_size - 1)) != 0) {
      throw InputError(what + ": tile_size must be a power of two in 64..1024, got " +
                       std::to_string(m.format.layout.tile_size));
    }
    m.format.layout.border = static_cast<int>(IntegerIn(j.at("border"), what, "border", 1, 4));
    m.min_level = static_cast<int>(
        IntegerIn(j.at("min_level"), what, "min_level", 0, TileKey::kMaxLevel));
    m.max_level = static_cast<int>(
        IntegerIn(j.at("max_level"), what, "max_level", 0, TileKey::kMaxLevel));
    m.kind = j.at("kind").get<std::string>();
    const auto type = ParseTileDataType(j.at("data_type").get<std::string>());
    const auto enc = ParseTileEncoding(j.at("encoding").get<std::string>());
    if (!type || !enc) throw InputError(what + ": unknown data_type or encoding");
    m.format.type = *type;
    m.format.encoding = *enc;
    m.format.scale = j.at("scale").get<double>();
    m.format.offset = j.at("offset").get<double>();
    if (!m.format.valid()) throw InputError(what + ": invalid tile format");
    if (m.kind != "elevation" && m.kind != "imagery") throw InputError(what + ": unknown kind");
    if ((m.kind == "imagery") != (m.format.type == TileDataType::kRgba8)) {
      throw InputError(what + ": kind and data_type disagree");
    }
    if (m.min_level < 0 || m.max_level < m.min_level || m.max_level > TileKey::kMaxLevel) {
      throw InputError(what + ": invalid levels");
    }
    m.srgb = j.at("srgb").get<bool>();
    if (m.kind == "elevation") {
      m.value_min = JsonNumberOrNaN(j.at("value_range").at(0));
      m.value_max = JsonNumberOrNaN(j.at("value_range").at(1));
    }
    const auto& c = j.at("coverage");
    m.global = c.at("global").get<bool>();
    m.west = c.at("west").get<double>();
    m.south = c.at("south").get<double>();
    m.east = c.at("east").get<double>();
    m.north = c.at("north").get<double>();
    for (const auto& l : j.at("levels")) {
      const int level = static_cast<int>(
          IntegerIn(l.at("level"), what, "a level's level", m.min_level, m.max_level));
      // At most every tile of the level: 6 * 4^level.
      const auto tiles = static_cast<std::uint64_t>(IntegerIn(
          l.at("tiles"), what, "a level's tiles", 0, std::int64_t{6} << (2 * level)));
      m.levels.push_back({level, tiles});
    }
    m.input_name = j.at("input").at("name").get<std::string>();
    m.input_size = static_cast<std::uint64_t>(IntegerIn(
        j.at("input").at("size"), what, "input size", 0, std::numeric_limits<std::int64_t>::max()));
    m.input_crc32 = j.at("input").at("crc32").get<std::string>();
    m.build_options = j.at("build").dump();
    if (j.contains("inputs")) {
      for (const auto& i : j.at("inputs")) {
        ManifestInput in;
        in.order = i.at("order").get<int>();
        in.path = i.at("path").get<std::string>();
        in.size = i.at("size").get<std::uint64_t>();
        in.crc32 = i.at("crc32").get<std::string>();
        in.vertical = i.at("vertical").get<std::string>();
        const auto& ic = i.at("coverage");
        in.global = ic.at("global").get<bool>();
        in.west = ic.at("west").get<double>();
        in.south = ic.at("south").get<double>();
        in.east = ic.at("east").get<double>();
        in.north = ic.at("north").get<double>();
        m.inputs.push_back(std::move(in));
      }
      const auto& v = j.at("vertical");
      m.vertical = v.at("datum").get<std::string>();
      if (!v.at("geoid").is_null()) {
        m.geoid_path = v["geoid"].at("path").get<std::string>();
        m.geoid_size = v["geoid"].at("size").get<std::uint64_t>();
        m.geoid_crc32 = v["geoid"].at("crc32").get<std::string>();
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + ": missing or invalid field (" + e.what() + ")");
  }
  return m;
}

}  // namespace planet
