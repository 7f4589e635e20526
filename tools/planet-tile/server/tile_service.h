// planet-tile serve: what each request gets (docs/server.md), independent of
// the HTTP library that carries it. TileService::Handle turns one parsed
// request into one response and never throws, so the network layer
// (http_server.h) only moves bytes.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "generations.h"
#include "http_util.h"
#include "planet/tile_cache.h"

namespace planet::server {

/// The parts of a request the service reads. Absent headers are empty.
struct Request {
  std::string_view method;  ///< "GET", "HEAD", ... (case-sensitive, RFC 9110)
  std::string_view target;  ///< the request target as sent ("/tiles/0/1/0/1.png?v=..")
  std::string_view if_none_match, range, if_range;
  std::string_view accept_encoding;  ///< for gzip of JSON bodies
};

/// One response. The body is either `text` or a slice of a cached tile's
/// bytes (no copy).
struct Response {
  int status = 200;
  /// Header fields besides Content-Length, Date, Server and Connection.
  std::vector<std::pair<std::string, std::string>> headers;
  std::string text;
  std::shared_ptr<const StoredTile> tile;
  ByteRange slice;    ///< of tile->bytes, when tile is set
  bool head = false;  ///< HEAD: Content-Length as for GET, no body sent
  /// The generation the response came from (also in X-Pyramid-Generation).
  std::string generation;

  /// The body bytes (for HEAD too: what GET would send).
  std::string_view body() const;
};

/// Counters the service keeps, for /health.
struct ServiceStats {
  std::uint64_t requests = 0;
  std::uint64_t status_2xx = 0, status_304 = 0, status_4xx = 0, status_5xx = 0;
  std::uint64_t store_errors = 0;  ///< tiles that should exist and could not be read
};

/// What the network layer reports in /health.
struct ConnectionStats {
  std::uint64_t open = 0;               ///< connections open now
  std::uint64_t idle_buffer_bytes = 0;  ///< buffer capacity held by connections between requests
};

/// How the service answers, besides the pyramid it serves.
struct ServiceOptions {
  /// Tile cache budget of each generation, bytes.
  std::size_t cache_bytes = std::size_t(256) << 20;
  /// The URL clients reach this server at ("https://tiles.example.org"),
  /// the prefix of /metadata's tile URLs; empty: root-relative URLs
  /// ("/tiles/..."). Never taken from the request's Host.
  std::string public_url;
  /// Seconds a superseded generation stays served for requests naming its
  /// version.
  int keep_generation_s = 60;
};

/// The HTTP face of one pyramid, following its generations.
class TileService {
 public:
  /// Serves `store`'s pyramid (and the generations later published at its
  /// path); `name` is the pyramid's path as given (shown in /metadata and
  /// /health). Throws InputError if the manifest's body or mapping is
  /// invalid, std::invalid_argument for a bad public_url.
  TileService(std::shared_ptr<const TileStore> store, std::string name,
              ServiceOptions options = {});
  ~TileService();

  /// The response to `request`. Thread-safe; never throws (a failure to read
  /// the store is a 503 or 500 with the reason).
  Response Handle(const Request& request) const;

  /// A JSON error response {"error": message, "status": status}.
  static Response Error(int status, const std::string& message);

  /// Switches to a new generation at the pyramid's path if there is one
  /// (ServedPyramid::Refresh); true when it switched. Thread-safe.
  bool Refresh() const;
  /// Calls Refresh every `period` on a thread of its own until the service
  /// is destroyed (the server: every 500 ms, so a new generation is served
  /// within a second). Call once.
  void Watch(std::chrono::milliseconds period);

  /// The current generation's version (8 hex digits): tile URLs in
  /// /metadata carry it as ?v=, a tile fetched with it is immutable.
  std::string version() const;
  /// Set once before serving: where /health gets the connection counters.
  void set_connection_stats(std::function<ConnectionStats()> source);

  ServiceStats stats() const;

 private:
  Response Route(const Request& request, const Target& target,
                 const std::shared_ptr<const Generation>& g) const;
  Response Tile(const Request& request, const Target& target,
               std::shared_ptr<const Generation> current) const;
  Response Metadata(const Generation& g) const;
  Response Health(const Generation& g) const;
  Response Sample(const Target& target, const Generation& g) const;
  Response Profile(const Target& target, const Generation& g) const;
  Response Index() const;
  void CountStoreError(const std::string& message) const;
  std::pair<std::uint64_t, std::string> RecentStoreErrors() const;

  mutable ServedPyramid pyramid_;  // Refresh switches generations; readers see one each
  std::string name_;
  ServiceOptions options_;
  std::int64_t started_ = 0;
  std::function<ConnectionStats()> connections_;
  mutable std::atomic<std::uint64_t> requests_{0}, s2xx_{0}, s304_{0}, s4xx_{0}, s5xx_{0};
  mutable std::atomic<std::uint64_t> store_errors_{0};
  mutable std::mutex errors_mutex_;
  mutable std::vector<std::int64_t> error_times_ms_;  ///< recent store errors (bounded)
  mutable std::string last_error_;
  std::atomic<bool> stop_watch_{false};
  std::thread watcher_;
};

/// The seconds of recent store errors that keep /health degraded.
inline constexpr int kHealthWindowSeconds = 5;

}  // namespace planet::server
