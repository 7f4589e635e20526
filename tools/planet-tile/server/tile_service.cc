#include "tile_service.h"

#include <libdeflate.h>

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
// JSON bodies at least this long are gzipped for clients that accept it.
constexpr std::size_t kGzipMinBytes = 1024;
// Store errors remembered for /health.
constexpr std::size_t kMaxErrorTimes = 4096;

std::int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string Gzip(std::string_view text) {
  struct Compressor {
    libdeflate_compressor* c = libdeflate_alloc_compressor(6);
    ~Compressor() { libdeflate_free_compressor(c); }
  };
  thread_local Compressor z;
  std::string out(libdeflate_gzip_compress_bound(z.c, text.size()), '\0');
  const std::size_t n =
      libdeflate_gzip_compress(z.c, text.data(), text.size(), out.data(), out.size());
  out.resize(n);
  return out;
}

// Whether `v` looks like a generation's version (8 lower-case hex digits).
bool IsVersion(std::string_view v) {
  return v.size() == 8 && v.find_first_not_of("0123456789abcdef") == std::string_view::npos;
}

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

TileService::TileService(std::shared_ptr<const TileStore> store, std::string name,
                         ServiceOptions options)
    : pyramid_(std::move(store), options.cache_bytes, options.keep_generation_s),
      name_(std::move(name)),
      options_(std::move(options)),
      started_(NowSeconds()) {
  std::string& url = options_.public_url;
  while (!url.empty() && url.back() == '/') url.pop_back();
  if (!url.empty() && url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0) {
    throw std::invalid_argument("public URL '" + url + "' does not start with http:// or https://");
  }
  if (url.find_first_of(" \t\r\n\"{}") != std::string::npos) {
    throw std::invalid_argument("public URL '" + url + "' holds a space, quote or brace");
  }
}

TileService::~TileService() {
  stop_watch_ = true;
  if (watcher_.joinable()) watcher_.join();
}

void TileService::Watch(std::chrono::milliseconds period) {
  watcher_ = std::thread([this, period] {
    auto next = std::chrono::steady_clock::now();
    while (!stop_watch_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (std::chrono::steady_clock::now() < next) continue;
      next = std::chrono::steady_clock::now() + period;
      Refresh();
    }
  });
}

bool TileService::Refresh() const { return pyramid_.Refresh(); }

std::string TileService::version() const { return pyramid_.current()->version; }

void TileService::set_connection_stats(std::function<ConnectionStats()> source) {
  connections_ = std::move(source);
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
  s.store_errors = store_errors_.load(std::memory_order_relaxed);
  return s;
}

void TileService::CountStoreError(const std::string& message) const {
  store_errors_.fetch_add(1, std::memory_order_relaxed);
  std::lock_guard lock(errors_mutex_);
  if (error_times_ms_.size() >= kMaxErrorTimes) {
    error_times_ms_.erase(error_times_ms_.begin(),
                          error_times_ms_.begin() + static_cast<std::ptrdiff_t>(kMaxErrorTimes / 2));
  }
  error_times_ms_.push_back(NowMs());
  last_error_ = message;
}

std::pair<std::uint64_t, std::string> TileService::RecentStoreErrors() const {
  std::lock_guard lock(errors_mutex_);
  const std::int64_t since = NowMs() - std::int64_t{kHealthWindowSeconds} * 1000;
  std::uint64_t n = 0;
  for (std::int64_t t : error_times_ms_) n += t >= since ? 1 : 0;
  return {n, last_error_};
}

Response TileService::Handle(const Request& request) const {
  requests_.fetch_add(1, std::memory_order_relaxed);
  const std::shared_ptr<const Generation> g = pyramid_.current();
  Response r;
  try {
    r = Route(request, ParseTarget(request.target), g);
  } catch (const HttpError& e) {
    r = Error(e.status, e.what());
  } catch (const std::invalid_argument& e) {
    r = Error(400, e.what());  // a place or level the library refuses
  } catch (const TileReadError& e) {
    // A tile the index lists could not be read: never an answer to keep.
    CountStoreError(e.what());
    const bool transient = e.kind() == TileReadError::Kind::kUnavailable;
    r = Error(transient ? 503 : 500, e.what());
    if (transient) r.headers.emplace_back("Retry-After", "1");
  } catch (const InputError& e) {
    CountStoreError(e.what());
    r = Error(500, e.what());  // the store could not be read, or a tile does not decode
  } catch (const std::exception& e) {
    r = Error(500, std::string("internal error: ") + e.what());
  }
  if (r.generation.empty()) r.generation = g->version;
  r.headers.emplace_back("X-Pyramid-Generation", r.generation);
  if (r.status == 405) r.headers.emplace_back("Allow", kAllow);
  if (!r.tile && !r.text.empty()) {
    r.headers.emplace_back("Vary", "Accept-Encoding");
    if (r.text.size() >= kGzipMinBytes && AcceptsGzip(request.accept_encoding)) {
      r.text = Gzip(r.text);
      r.headers.emplace_back("Content-Encoding", "gzip");
    }
  }
  if (request.method == "HEAD") r.head = true;
  const int s = r.status;
  (s == 304 ? s304_ : s >= 500 ? s5xx_ : s >= 400 ? s4xx_ : s2xx_)
      .fetch_add(1, std::memory_order_relaxed);
  return r;
}

Response TileService::Route(const Request& request, const Target& target,
                            const std::shared_ptr<const Generation>& g) const {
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
  if (endpoint == "tiles") return Tile(request, target, g);
  if (endpoint == "metadata") return Metadata(*g);
  if (endpoint == "health") return Health(*g);
  if (endpoint == "sample") return Sample(target, *g);
  if (endpoint == "profile") return Profile(target, *g);
  return Index();
}

Response TileService::Tile(const Request& request, const Target& target,
                           std::shared_ptr<const Generation> g) const {
  target.AllowOnly({"v"});
  // The generation: the one ?v= names (still kept), else the current one
  // (the request's, `g`).
  std::optional<std::string> v = target.Param("v");
  if (v && *v != g->version) {
    if (!IsVersion(*v)) {
      throw HttpError(400, "v must be a pyramid version as /metadata gives it (8 hex digits)");
    }
    std::shared_ptr<const Generation> named = pyramid_.Find(*v);
    if (!named) {
      const std::string current = g->version;
      Response e = Error(404, "version " + *v + " of this pyramid is no longer served; the "
                              "current version is " + current + " (see /metadata)");
      json j = json::parse(e.text);
      j["current_version"] = current;
      e = JsonResponse(404, j);
      e.generation = current;
      return e;
    }
    g = std::move(named);
  }
  const PyramidManifest& m = g->cache->manifest();
  const std::string ext = m.format.extension();
  const auto& seg = target.segments;
  if (seg.size() != 5 || target.escaped || target.trailing_slash) {
    throw HttpError(400, "a tile's URL is /tiles/{face}/{level}/{x}/{y}." + ext +
                             " exactly (no % escapes, no trailing '/')");
  }
  // The last segment carries the stored format's extension.
  std::string_view y_text = seg[4];
  const std::size_t dot = y_text.find('.');
  if (dot == std::string_view::npos) {
    throw HttpError(400, "a tile's URL ends in its format's extension: /tiles/" + seg[1] + "/" +
                             seg[2] + "/" + seg[3] + "/" + seg[4] + "." + ext);
  }
  const std::string_view got = y_text.substr(dot + 1);
  y_text = y_text.substr(0, dot);
  if (got.empty()) throw HttpError(400, "tile name '" + seg[4] + "' ends in an empty extension");
  if (got != ext) {
    throw HttpError(404, "this pyramid stores ." + ext + " tiles, not ." +
                             std::string(got.substr(0, 16)));
  }
  const std::int64_t face = ParseCanonicalIndex(seg[1], "face");
  const std::int64_t level = ParseCanonicalIndex(seg[2], "level");
  const std::int64_t x = ParseCanonicalIndex(seg[3], "x");
  const std::int64_t y = ParseCanonicalIndex(y_text, "y");
  const std::string name = std::to_string(face) + "/" + std::to_string(level) + "/" +
                           std::to_string(x) + "/" + std::to_string(y);
  if (face > 5) throw HttpError(404, "tile " + name + ": face is outside 0..5");
  if (level < m.min_level || level > m.max_level) {
    throw HttpError(404, "tile " + name + ": the pyramid has levels " +
                             std::to_string(m.min_level) + ".." + std::to_string(m.max_level));
  }
  const std::int64_t n = std::int64_t{1} << level;
  if (x >= n || y >= n) {
    throw HttpError(404, "tile " + name + ": x and y must be in 0.." + std::to_string(n - 1) +
                             " at level " + std::to_string(level));
  }
  const TileKey key(static_cast<Face>(face), static_cast<int>(level),
                    static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y));
  std::shared_ptr<const StoredTile> tile = g->cache->Bytes(key);
  if (!tile) throw HttpError(404, "tile " + name + " is not in the pyramid (outside its coverage)");

  Response r;
  r.generation = g->version;
  r.headers.reserve(8);
  r.headers.emplace_back("ETag", tile->etag);
  // Under its version a tile's bytes never change; without one, the URL
  // follows the generations: revalidate (the ETag makes that cheap).
  r.headers.emplace_back("Cache-Control", v ? "public, max-age=31536000, immutable" : "no-cache");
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
      e.generation = g->version;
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

Response TileService::Metadata(const Generation& g) const {
  const PyramidManifest& m = g.cache->manifest();
  json j;
  j["tilejson"] = "3.0.0";
  j["name"] = name_;
  j["scheme"] = "libplanet-cube";
  // From --public-url, or root-relative: never from the request's Host.
  j["tiles"] = json::array({options_.public_url + "/tiles/{face}/{level}/{x}/{y}." +
                            m.format.extension() + "?v=" + g.version});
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
  j["version"] = g.version;
  j["manifest"] = json::parse(g.manifest_json);
  Response r = JsonResponse(200, j);
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

Response TileService::Health(const Generation& g) const {
  const TileCacheStats c = g.cache->stats();
  const ServiceStats s = stats();
  const auto [recent, last] = RecentStoreErrors();
  const std::string refresh_error = pyramid_.refresh_error();
  const bool degraded = recent > 0 || !refresh_error.empty();
  json j;
  j["status"] = degraded ? "degraded" : "ok";
  j["version"] = LibraryVersion();
  j["pyramid"] = name_;
  j["generation"] = g.version;
  j["generations_kept"] = pyramid_.kept_versions();
  j["generation_switches"] = pyramid_.switches();
  j["uptime_s"] = NowSeconds() - started_;
  j["requests"] = s.requests;
  j["responses"] = {{"2xx", s.status_2xx}, {"304", s.status_304}, {"4xx", s.status_4xx},
                    {"5xx", s.status_5xx}};
  j["store_errors"] = {{"last_" + std::to_string(kHealthWindowSeconds) + "s", recent},
                       {"total", s.store_errors},
                       {"last", last.empty() ? json(nullptr) : json(last)}};
  j["refresh_error"] = refresh_error.empty() ? json(nullptr) : json(refresh_error);
  j["cache"] = {{"hits", c.hits},       {"joined", c.joined}, {"misses", c.misses},
                {"evictions", c.evictions}, {"entries", c.entries}, {"bytes", c.bytes},
                {"budget", c.budget}};
  if (connections_) {
    const ConnectionStats cs = connections_();
    j["connections"] = {{"open", cs.open}, {"idle_buffer_bytes", cs.idle_buffer_bytes}};
  }
  Response r = JsonResponse(degraded ? 503 : 200, j);
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

namespace {

// A place's sample, or the error its tile gave (a multi-point answer marks
// the point and goes on).
json SampleOrError(const TileCache& cache, const PyramidManifest& m, double lat, double lon,
                   std::optional<int> level, int l,
                   const std::function<void(const std::string&)>& count) {
  try {
    return SampleJson(m, lat, lon, l, cache.Sample(lat, lon, level));
  } catch (const InputError& e) {
    count(e.what());
    const auto* t = dynamic_cast<const TileReadError*>(&e);
    const int status = t && t->kind() == TileReadError::Kind::kUnavailable ? 503 : 500;
    return json{{"lat", lat}, {"lon", lon}, {"level", l}, {"error", e.what()}, {"status", status}};
  }
}

}  // namespace

Response TileService::Sample(const Target& target, const Generation& g) const {
  const PyramidManifest& m = g.cache->manifest();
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
    json list = json::array();
    const auto count = [this](const std::string& why) { CountStoreError(why); };
    for (const LatLon& p : places) {
      list.push_back(SampleOrError(*g.cache, m, p.lat, p.lon, level, l, count));
    }
    return JsonResponse(200, json{{"level", l}, {"samples", list}});
  }
  std::optional<std::string> lat_text = target.Param("lat"), lon_text = target.Param("lon");
  if (!lat_text || !lon_text) throw HttpError(400, "sample needs lat and lon (or points)");
  const auto [lat, lon] = ParseLatLon(*lat_text + "," + *lon_text, "place");
  return JsonResponse(200, SampleJson(m, lat, lon, l, g.cache->Sample(lat, lon, level)));
}

Response TileService::Profile(const Target& target, const Generation& g) const {
  const PyramidManifest& m = g.cache->manifest();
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
      g.cache->Profile({lat0, lon0}, {lat1, lon1}, n, level);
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
  j["endpoints"] = {"/metadata", "/tiles/{face}/{level}/{x}/{y}.{ext}[?v=version]",
                    "/sample?lat=..&lon=..[&level=..] or ?points=lat,lon;lat,lon",
                    "/profile?from=lat,lon&to=lat,lon[&n=100][&level=..]", "/health"};
  return JsonResponse(200, j);
}

}  // namespace planet::server
