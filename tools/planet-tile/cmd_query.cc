// planet-tile query: where a place falls in the tile pyramid, or what a tile
// is (corners, centre, area, parent, children, neighbours).
#include <charconv>
#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_util.h"
#include "planet/body.h"
#include "planet/store.h"
#include "planet/tile.h"

namespace planet::cli {
namespace {

struct QueryOptions {
  std::optional<std::string> lat, lon, level, tile;
  std::optional<std::string> pyramid;  // take body, mapping and layout from it
  std::string method = kDefaultMappingName;  // the library's default, Mapping()
  std::optional<double> param;
  std::string body = "wgs84";
  std::string tile_size = "256";
  std::string border = "1";
  bool json = false;
};

double FiniteNumber(const std::string& option, const std::string& text) {
  const std::optional<double> x = ParseDouble(text);
  if (!x) throw UsageError(option + " '" + text + "' is not a finite number");
  return *x;
}

// A whole decimal integer in [lo, hi]; `what` names it in the error.
int IntegerIn(const std::string& option, const std::string& text, int lo, int hi) {
  int x = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, x);
  if (text.empty() || ec != std::errc() || ptr != end) {
    if (ec == std::errc::result_out_of_range) {
      throw UsageError(option + " " + text + " is out of range " + std::to_string(lo) + ".." +
                       std::to_string(hi));
    }
    throw UsageError(option + " '" + text + "' is not an integer");
  }
  if (x < lo || x > hi) {
    throw UsageError(option + " " + text + " is out of range " + std::to_string(lo) + ".." +
                     std::to_string(hi));
  }
  return x;
}

std::string HexId(std::uint64_t id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%016" PRIx64, id);
  return buf;
}

nlohmann::json LatLonJson(const LatLon& g) { return nlohmann::json::array({g.lat, g.lon}); }

std::string LatLonText(const LatLon& g) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12g %.12g", g.lat, g.lon);
  return buf;
}

constexpr const char* kEdgeNames[4] = {"left", "right", "top", "bottom"};
constexpr const char* kCornerNames[4] = {"top_left", "top_right", "bottom_right", "bottom_left"};

// The description of a tile shared by both forms of the query.
nlohmann::json TileJson(const Body& body, const Mapping& mapping, const TileKey& t) {
  nlohmann::json j;
  j["face"] = t.face();
  j["level"] = t.level();
  j["x"] = t.x();
  j["y"] = t.y();
  j["key"] = t.ToString();
  j["id"] = t.id();
  j["id_hex"] = HexId(t.id());
  j["corners"] = nlohmann::json::array();
  for (const LatLon& c : TileCorners(body, mapping, t)) j["corners"].push_back(LatLonJson(c));
  j["center"] = LatLonJson(TileCenter(body, mapping, t));
  j["area_m2"] = TileArea(body, mapping, t);
  j["parent"] = t.level() > 0 ? nlohmann::json(t.parent().ToString()) : nlohmann::json();
  j["children"] = nlohmann::json::array();
  if (t.level() < TileKey::kMaxLevel) {
    for (const TileKey& c : t.children()) j["children"].push_back(c.ToString());
  }
  nlohmann::json n = nlohmann::json::object();
  const std::array<TileKey, 4> edges = t.EdgeNeighbors();
  for (int i = 0; i < 4; ++i) n[kEdgeNames[i]] = edges[i].ToString();
  for (int i = 0; i < 4; ++i) {
    const std::optional<TileKey> c = t.CornerNeighbor(static_cast<TileCorner>(i));
    n[kCornerNames[i]] = c ? nlohmann::json(c->ToString()) : nlohmann::json();
  }
  j["neighbors"] = n;
  return j;
}

std::string TileText(const nlohmann::json& j) {
  std::string s;
  s += "key       " + j["key"].get<std::string>() + "\n";
  s += "id        " + std::to_string(j["id"].get<std::uint64_t>()) + " (" +
       j["id_hex"].get<std::string>() + ")\n";
  s += "corners   (lat lon degrees; top-left, top-right, bottom-right, bottom-left)\n";
  for (const auto& c : j["corners"]) s += "          " + LatLonText({c[0], c[1]}) + "\n";
  s += "center    " + LatLonText({j["center"][0], j["center"][1]}) + "\n";
  char area[64];
  std::snprintf(area, sizeof area, "%.10g", j["area_m2"].get<double>());
  s += "area      " + std::string(area) + " m^2\n";
  s += "parent    " +
       (j["parent"].is_null() ? std::string("none (level 0)") : j["parent"].get<std::string>()) +
       "\n";
  s += "children ";
  if (j["children"].empty()) s += " none (deepest level)";
  for (const auto& c : j["children"]) s += " " + c.get<std::string>();
  s += "\n";
  s += "neighbors\n";
  for (const char* name : kEdgeNames) {
    s += "  " + std::string(name) + std::string(14 - std::string(name).size(), ' ') +
         j["neighbors"][name].get<std::string>() + "\n";
  }
  for (const char* name : kCornerNames) {
    const auto& n = j["neighbors"][name];
    s += "  " + std::string(name) + std::string(14 - std::string(name).size(), ' ') +
         (n.is_null() ? std::string("none (cube corner: only 3 tiles meet)")
                      : n.get<std::string>()) +
         "\n";
  }
  return s;
}

int RunQuery(const QueryOptions& o) {
  const bool by_place = o.lat || o.lon || o.level;
  if (by_place && o.tile) {
    throw UsageError("give either --lat, --lon and --level, or --tile, not both");
  }
  if (!by_place && !o.tile) {
    throw UsageError("give --lat, --lon and --level, or --tile F/L/X/Y");
  }
  if (o.pyramid && !by_place) {
    throw UsageError("--pyramid locates a place: give --lat and --lon (and optionally --level)");
  }
  if (by_place && !(o.lat && o.lon && (o.level || o.pyramid))) {
    throw UsageError(std::string("missing ") +
                     (!o.lat   ? "--lat"
                      : !o.lon ? "--lon"
                               : "--level") +
                     ": a place needs --lat, --lon and --level");
  }
  std::unique_ptr<TileStore> store;
  if (o.pyramid) store = TileStore::Open(*o.pyramid);
  const Mapping mapping =
      store ? store->manifest().GetMapping() : MappingFromOptions(o.method, o.param);
  Body body;
  try {
    body = store ? store->manifest().GetBody() : Body::Parse(o.body);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--body: ") + e.what());
  }

  nlohmann::json j;
  if (o.tile) {
    TileKey t;
    try {
      t = TileKey::Parse(*o.tile);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--tile: ") + e.what());
    }
    j = TileJson(body, mapping, t);
  } else {
    const double lat = FiniteNumber("--lat", *o.lat);
    const double lon = FiniteNumber("--lon", *o.lon);
    if (lat < -90 || lat > 90) {
      throw UsageError("--lat " + *o.lat + " is outside [-90, 90] degrees");
    }
    int level = 0;
    TileLayout layout;
    if (store) {
      const PyramidManifest& m = store->manifest();
      level = o.level ? IntegerIn("--level", *o.level, m.min_level, m.max_level) : m.max_level;
      layout = m.format.layout;
    } else {
      level = IntegerIn("--level", *o.level, 0, TileKey::kMaxLevel);
      layout = {IntegerIn("--tile-size", o.tile_size, 1, 65536),
                IntegerIn("--border", o.border, 0, 65536)};
    }
    const PixelLocation p = LocatePixel(body, mapping, lat, lon, level, layout);
    j = TileJson(body, mapping, p.tile);
    j["query"] = LatLonJson({lat, WrapLongitude(lon)});
    j["pixel"] = nlohmann::json::array({p.px, p.py});
    j["tile_size"] = layout.tile_size;
    j["border"] = layout.border;
    if (store) {
      const bool present = store->ReadBytes(p.tile).has_value();
      nlohmann::json pj;
      pj["pyramid"] = *o.pyramid;
      pj["format"] = StoreFormatName(store->format());
      pj["present"] = present;
      pj["path"] = store->format() == StoreFormat::kDirectory
                       ? nlohmann::json(DirectoryTilePath(p.tile, store->manifest().format))
                       : nlohmann::json();
      pj["id"] = p.tile.id();
      // Position in the stored image, border included (pixel-is-area).
      pj["pixel"] = nlohmann::json::array({p.px, p.py});
      pj["stored_size"] = store->manifest().format.stored_size();
      j["pyramid"] = pj;
    }
  }
  j["method"] = mapping.ToString();
  j["body"] = body.ToString();

  std::string out;
  if (o.json) {
    out = j.dump(2) + "\n";
  } else {
    if (j.contains("query")) {
      out += "query     " + LatLonText({j["query"][0], j["query"][1]}) + " on " + body.ToString() +
             ", " + mapping.ToString() + "\n";
    } else {
      out += "tile      on " + body.ToString() + ", " + mapping.ToString() + "\n";
    }
    out += TileText(j);
    if (j.contains("pixel")) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "pixel     %.6f %.6f (tile size %d, border %d)\n",
                    j["pixel"][0].get<double>(), j["pixel"][1].get<double>(),
                    j["tile_size"].get<int>(), j["border"].get<int>());
      out += buf;
    }
    if (j.contains("pyramid")) {
      const auto& pj = j["pyramid"];
      out += "pyramid   " + pj["pyramid"].get<std::string>() + " (" +
             pj["format"].get<std::string>() + "), tile " +
             (pj["present"].get<bool>() ? "present" : "absent") +
             (pj["path"].is_null() ? std::string(", key id ") + std::to_string(pj["id"].get<std::uint64_t>())
                                   : ", path " + pj["path"].get<std::string>()) +
             "\n";
    }
  }
  std::fwrite(out.data(), 1, out.size(), stdout);
  return 0;
}

}  // namespace

void AddQueryCommand(CLI::App& app, Runner& run) {
  auto opts = std::make_shared<QueryOptions>();
  CLI::App* cmd = app.add_subcommand(
      "query",
      "Locate a place (--lat, --lon, --level) in the tile pyramid: its tile key, id, "
      "pixel position, and the tile's corners and centre; or describe a tile (--tile "
      "F/L/X/Y): corners, centre, area, parent, children and neighbours. Corners are "
      "listed top-left, top-right, bottom-right, bottom-left in image terms, each as "
      "lat lon degrees.");
  cmd->add_option("--lat", opts->lat, "Geodetic latitude, degrees, in [-90, 90]")
      ->type_name("DEGREES");
  cmd->add_option("--lon", opts->lon, "Longitude, degrees (any finite value, wrapped)")
      ->type_name("DEGREES");
  cmd->add_option("--level", opts->level, "Tile level, 0.." + std::to_string(TileKey::kMaxLevel))
      ->type_name("L");
  cmd->add_option("--tile", opts->tile, "A tile key F/L/X/Y (face/level/x/y)")
      ->type_name("F/L/X/Y");
  AddMappingOptions(*cmd, opts->method, opts->param);
  cmd->add_option("--body", opts->body,
                  "Body: wgs84, sphere, moon, mars, sphere:R or a,b (radii in metres)")
      ->type_name("BODY")
      ->capture_default_str();
  cmd->add_option("--tile-size", opts->tile_size,
                  "Interior pixels per tile side, N (place queries)")
      ->type_name("N")
      ->capture_default_str();
  cmd->add_option("--border", opts->border, "Border pixels on each side, B (place queries)")
      ->type_name("B")
      ->capture_default_str();
  cmd->add_option("--pyramid", opts->pyramid,
                  "A pyramid (directory or archive): body, mapping, tile size and border come "
                  "from its manifest, --level defaults to its deepest, and the output adds the "
                  "tile's place in it (pyramid: format, present, path relative to a directory "
                  "pyramid, id, pixel including the border)")
      ->type_name("PYRAMID")
      // The pyramid's own: another could only be a mistake.
      ->excludes(cmd->get_option("--method"))
      ->excludes(cmd->get_option("--param"))
      ->excludes(cmd->get_option("--body"))
      ->excludes(cmd->get_option("--tile-size"))
      ->excludes(cmd->get_option("--border"));
  cmd->add_flag("--json", opts->json,
                "Print JSON: face, level, x, y, key, id (a number) and id_hex (a string, "
                "exact in JavaScript), corners, center, area_m2, parent, children, "
                "neighbors (null at a cube corner); for a place also query, pixel, tile_size "
                "and border");
  cmd->callback([&run, opts] { run = [opts] { return RunQuery(*opts); }; });
}

}  // namespace planet::cli
