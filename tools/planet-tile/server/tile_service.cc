#include "tile_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "planet/raster.h"
#include "planet/version.h"

namespace planet::server {

namespace {

using nlohmann::json;

constexpr const char* kJson = "application/json";
constexpr const char* kAllow = "GET, HEAD, OPTIONS";
constexpr int kMaxHttpProfilePoints = 10000;
constexpr std::size_t kMaxHttpSamplePoints = 1000;

std::int64_t NowSeconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Response JsonResponse(int status, const json& body) {
  Response r;
  r.status = status;
  // Messages echo request text, which need not be UTF-8 ("/%ff"): replace
  // invalid bytes (U+FFFD) rather than throw, which killed the server.
  r.text = body.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  r.headers.emplace_back("Content-Type", kJson);
  return r;
}

// A number for JSON: NaN (no data) as null.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json SampleJson(const PyramidManifest& m, double lat, double lon, int level,
                const PyramidSample& s) {
  json j;
  j["lat"] = lat;
  j["lon"] = lon;
  j["level"] = level;
  j["tile"] = s.location.tile.ToString();
  j["pixel"] = {s.location.px, s.location.py};
  j["present"] = s.present;
  j["valid"] = s.valid;
  // The keys of `planet-tile sample --json`: "value" (elevation) or
  // "rgba" (imagery), null where the pyramid has no data.
  if (m.kind == "elevation") {
    j["value"] = s.valid ? Number(s.values.at(0)) : json(nullptr);
  } else if (s.valid) {
    json rgba = json::array();
    for (double v : s.values) rgba.push_back(Number(v));
    j["rgba"] = rgba;
  } else {
    j["rgba"] = nullptr;
  }
  return j;
}

std::optional<int> LevelParam(const Target& target, const PyramidManifest& m) {
  std::optional<std::string> text = target.Param("level");
  if (!text) return std::nullopt;
  return static_cast<int>(ParseInteger(*text, "level", m.min_level, m.max_level));
}

const char* ContentType(const TileFormat& format) {
  return format.encoding == TileEncoding::kPng ? "image/png" : "application/octet-stream";
}

}  // namespace

std::string_view Response::body() const {
  if (tile) {
    return {reinterpret_cast<const char*>(tile->bytes.data()) + slice.first,
            static_cast<std::size_t>(slice.length)};
  }
  return text;
}

TileService::TileService(std::shared_ptr<const TileCache> cache, std::string name)
    : cache_(std::move(cache)), name_(std::move(name)), started_(NowSeconds()) {
  manifest_json_ = cache_->manifest().ToJson();
  const std::string tag = StrongETag(std::span<const std::uint8_t>(
      reinterpret_cast<const std::uint8_t*>(manifest_json_.data()), manifest_json_.size()));
  // "\"<len>-<crc>\"": the CRC part.
  version_ = tag.substr(tag.find('-') + 1, 8);
}

Response TileService::Error(int status, const std::string& message) {
  return JsonResponse(status, json{{"error", message}, {"status", status}});
}

ServiceStats TileService::stats() const {
  ServiceStats s;
  s.requests = requests_.load(std::memory_order_relaxed);
  s.status_2xx = s2xx_.load(std::memory_order_relaxed);
  s.status_304 = s304_.load(std::memory_order_relaxed);
  s.status_4xx = s4xx_.load(std::memory_order_relaxed);
  s.status_5xx = s5xx_.load(std::memory_order_relaxed);
  return s;
}

Response TileService::Handle(const Request& request) const {
  requests_.fetch_add(1, std::memory_order_relaxed);
  Response r;
  try {
    r = Route(request);
  } catch (const HttpError& e) {
    r = Error(e.status, e.what());
  } catch (const std::invalid_argument& e) {
    r = Error(400, e.what());  // a place or level the library refuses
  } catch (const InputError& e) {
    r = Error(500, e.what());  // the store could not be read
  } catch (const std::exception& e) {
    r = Error(500, std::string("internal error: ") + e.what());
  }
  if (r.status == 405) r.headers.emplace_back("Allow", kAllow);
  if (request.method == "HEAD") r.head = true;
  const int s = r.status;
  (s == 304 ? s304_ : s >= 500 ? s5xx_ : s >= 400 ? s4xx_ : s2xx_)
      .fetch_add(1, std::memory_order_relaxed);
  return r;
}

Response TileService::Route(const Request& request) const {
  const Target target = ParseTarget(request.target);
  const auto& seg = target.segments;
  const std::string endpoint = seg.empty() ? "" : seg[0];
  const bool known = endpoint.empty() || endpoint == "tiles" || endpoint == "metadata" ||
                     endpoint == "health" || endpoint == "sample" || endpoint == "profile";
  if (!known) throw HttpError(404, "no such endpoint '/" + endpoint + "' (see /)");
  if (endpoint != "tiles" && seg.size() > 1) {
    throw HttpError(404, "no such resource under '/" + endpoint + "'");
  }
  if (request.method == "OPTIONS") {
    // A CORS preflight: any origin may GET and HEAD, with the headers a tile
    // client sends.
    Response r;
    r.status = 204;
    r.headers.emplace_back("Allow", kAllow);
    r.headers.emplace_back("Access-Control-Allow-Methods", kAllow);
    r.headers.emplace_back("Access-Control-Allow-Headers", "Range, If-None-Match, If-Range");
    r.headers.emplace_back("Access-Control-Max-Age", "86400");
    return r;
  }
  if (request.method != "GET" && request.method != "HEAD") {
    throw HttpError(405, "method " + std::string(request.method.substr(0, 16)) +
                             " is not allowed (GET, HEAD, OPTIONS)");
  }
  if (endpoint == "tiles") return Tile(request, target);
  if (endpoint == "metadata") return Metadata(request);
  if (endpoint == "health") return Health();
  if (endpoint == "sample") return Sample(target);
  if (endpoint == "profile") return Profile(target);
  return Index();
}

Response TileService::Tile(const Request& request, const Target& target) const {
  const PyramidManifest& m = cache_->manifest();
  const auto& seg = target.segments;
  if (seg.size() != 5) {
    throw HttpError(400, "a tile is /tiles/{face}/{level}/{x}/{y}[." +
                             std::string(m.format.extension()) + "], not " +
                             std::to_string(seg.size() - 1) + " path segments");
  }
  // The last segment may carry the stored format's extension.
  std::string_view y_text = seg[4];
  const std::size_t dot = y_text.find('.');
  if (dot != std::string_view::npos) {
    const std::string_view ext = y_text.substr(dot + 1);
    y_text = y_text.substr(0, dot);
    if (ext.empty()) throw HttpError(400, "tile name '" + seg[4] + "' ends in an empty extension");
    if (ext != m.format.extension()) {
      throw HttpError(404, "this pyramid stores ." + std::string(m.format.extension()) +
                               " tiles, not ." + std::string(ext.substr(0, 16)));
    }
  }
  constexpr std::int64_t kBig = 9999999999;
  const std::int64_t face = ParseInteger(seg[1], "face", -kBig, kBig);
  const std::int64_t level = ParseInteger(seg[2], "level", -kBig, kBig);
  const std::int64_t x = ParseInteger(seg[3], "x", -kBig, kBig);
  const std::int64_t y = ParseInteger(y_text, "y", -kBig, kBig);
  const std::string name = std::to_string(face) + "/" + std::to_string(level) + "/" +
                           std::to_string(x) + "/" + std::to_string(y);
  if (face < 0 || face > 5) throw HttpError(404, "tile " + name + ": face is outside 0..5");
  if (level < m.min_level || level > m.max_level) {
    throw HttpError(404, "tile " + name + ": the pyramid has levels " +
                             std::to_string(m.min_level) + ".." + std::to_string(m.max_level));
  }
  const std::int64_t n = std::int64_t{1} << level;
  if (x < 0 || x >= n || y < 0 || y >= n) {
    throw HttpError(404, "tile " + name + ": x and y must be in 0.." + std::to_string(n - 1) +
                             " at level " + std::to_string(level));
  }
  const TileKey key(static_cast<Face>(face), static_cast<int>(level),
                    static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y));
  std::shared_ptr<const StoredTile> tile = cache_->Bytes(key);
  if (!tile) throw HttpError(404, "tile " + name + " is not in the pyramid (outside its coverage)");

  Response r;
  r.headers.emplace_back("ETag", tile->etag);
  std::optional<std::string> v = target.Param("v");
  r.headers.emplace_back("Cache-Control", v && *v == version_
                                              ? "public, max-age=31536000, immutable"
                                              : "public, max-age=3600");
  r.headers.emplace_back("Accept-Ranges", "bytes");
  if (!request.if_none_match.empty() && IfNoneMatchMatches(request.if_none_match, tile->etag)) {
    r.status = 304;
    return r;
  }
  r.headers.emplace_back("Content-Type", ContentType(m.format));
  r.tile = tile;
  r.slice = ByteRange{0, tile->bytes.size()};
  // If-Range: a range only while the client's copy is this one.
  const bool range_applies =
      !request.range.empty() && (request.if_range.empty() || request.if_range == tile->etag);
  if (range_applies) {
    const RangeRequest range = ParseRange(request.range, tile->bytes.size());
    if (range.unsatisfiable) {
      Response e = Error(416, "range " + std::string(request.range.substr(0, 40)) +
                                  " lies outside the tile's " +
                                  std::to_string(tile->bytes.size()) + " bytes");
      e.headers.emplace_back("Content-Range", "bytes */" + std::to_string(tile->bytes.size()));
      return e;
    }
    if (range.range) {
      r.status = 206;
      r.slice = *range.range;
      r.headers.emplace_back("Content-Range",
                             "bytes " + std::to_string(r.slice.first) + "-" +
                                 std::to_string(r.slice.first + r.slice.length - 1) + "/" +
                                 std::to_string(tile->bytes.size()));
    }
  }
  return r;
}

Response TileService::Metadata(const Request& request) const {
  const PyramidManifest& m = cache_->manifest();
  const std::string base =
      request.host.empty() ? std::string() : "http://" + std::string(request.host.substr(0, 255));
  json j;
  j["tilejson"] = "3.0.0";
  j["name"] = name_;
  j["scheme"] = "libplanet-cube";
  j["tiles"] = json::array({base + "/tiles/{face}/{level}/{x}/{y}." + m.format.extension() +
                            "?v=" + version_});
  j["minzoom"] = m.min_level;
  j["maxzoom"] = m.max_level;
  // TileJSON bounds: the input's extent (pixel edges may lie a half pixel
  // past the poles and the antimeridian), clamped to the globe.
  if (m.global) {
    j["bounds"] = {-180, -90, 180, 90};
  } else {
    j["bounds"] = {m.west, std::max(m.south, -90.0), m.east, std::min(m.north, 90.0)};
  }
  j["format"] = m.format.extension();
  j["version"] = version_;
  j["manifest"] = json::parse(manifest_json_);
  Response r = JsonResponse(200, j);
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

Response TileService::Health() const {
  const TileCacheStats c = cache_->stats();
  const ServiceStats s = stats();
  json j;
  j["status"] = "ok";
  j["version"] = LibraryVersion();
  j["pyramid"] = name_;
  j["uptime_s"] = NowSeconds() - started_;
  j["requests"] = s.requests;
  j["responses"] = {{"2xx", s.status_2xx}, {"304", s.status_304}, {"4xx", s.status_4xx},
                    {"5xx", s.status_5xx}};
  j["cache"] = {{"hits", c.hits},       {"misses", c.misses}, {"evictions", c.evictions},
                {"entries", c.entries}, {"bytes", c.bytes},   {"budget", c.budget}};
  Response r = JsonResponse(200, j);
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

Response TileService::Sample(const Target& target) const {
  const PyramidManifest& m = cache_->manifest();
  target.AllowOnly({"lat", "lon", "level", "points"});
  const std::optional<int> level = LevelParam(target, m);
  const int l = level.value_or(m.max_level);
  std::optional<std::string> points = target.Param("points");
  if (points) {
    if (target.Param("lat") || target.Param("lon")) {
      throw HttpError(400, "give either lat and lon or points, not both");
    }
    // points=lat,lon;lat,lon;...
    std::vector<LatLon> places;
    std::string_view rest = *points;
    while (!rest.empty()) {
      const std::size_t semi = rest.find(';');
      if (places.size() == kMaxHttpSamplePoints) {
        throw HttpError(400, "more than " + std::to_string(kMaxHttpSamplePoints) + " points");
      }
      const auto [lat, lon] = ParseLatLon(rest.substr(0, semi), "point");
      places.push_back({lat, lon});
      if (semi == std::string_view::npos) break;
      rest.remove_prefix(semi + 1);
    }
    if (places.empty()) throw HttpError(400, "points is empty");
    const std::vector<PyramidSample> samples = cache_->SampleMany(places, level);
    json list = json::array();
    for (std::size_t k = 0; k < places.size(); ++k) {
      list.push_back(SampleJson(m, places[k].lat, places[k].lon, l, samples[k]));
    }
    return JsonResponse(200, json{{"level", l}, {"samples", list}});
  }
  std::optional<std::string> lat_text = target.Param("lat"), lon_text = target.Param("lon");
  if (!lat_text || !lon_text) throw HttpError(400, "sample needs lat and lon (or points)");
  const auto [lat, lon] = ParseLatLon(*lat_text + "," + *lon_text, "place");
  return JsonResponse(200, SampleJson(m, lat, lon, l, cache_->Sample(lat, lon, level)));
}

Response TileService::Profile(const Target& target) const {
  const PyramidManifest& m = cache_->manifest();
  target.AllowOnly({"from", "to", "n", "level"});
  std::optional<std::string> from_text = target.Param("from"), to_text = target.Param("to");
  if (!from_text || !to_text) throw HttpError(400, "profile needs from=lat,lon and to=lat,lon");
  const auto [lat0, lon0] = ParseLatLon(*from_text, "from");
  const auto [lat1, lon1] = ParseLatLon(*to_text, "to");
  std::optional<std::string> n_text = target.Param("n");
  const int n = n_text ? static_cast<int>(ParseInteger(*n_text, "n", 2, kMaxHttpProfilePoints))
                       : 100;
  const std::optional<int> level = LevelParam(target, m);
  const std::vector<ProfilePoint> points =
      cache_->Profile({lat0, lon0}, {lat1, lon1}, n, level);
  json list = json::array();
  for (const ProfilePoint& p : points) {
    json e = SampleJson(m, p.place.lat, p.place.lon, level.value_or(m.max_level), p.sample);
    e["distance_m"] = p.distance_m;
    list.push_back(std::move(e));
  }
  json j;
  j["from"] = {lat0, lon0};
  j["to"] = {lat1, lon1};
  j["n"] = n;
  j["level"] = level.value_or(m.max_level);
  j["distance_m"] = points.back().distance_m;
  j["points"] = std::move(list);
  return JsonResponse(200, j);
}

Response TileService::Index() const {
  json j;
  j["service"] = "planet-tile serve";
  j["pyramid"] = name_;
  j["endpoints"] = {"/metadata", "/tiles/{face}/{level}/{x}/{y}",
                    "/sample?lat=..&lon=..[&level=..] or ?points=lat,lon;lat,lon",
                    "/profile?from=lat,lon&to=lat,lon[&n=100][&level=..]", "/health"};
  return JsonResponse(200, j);
}

}  // namespace planet::server
