// planet-tile serve: what each request gets (docs/server.md), independent of
// the HTTP library that carries it. TileService::Handle turns one parsed
// request into one response and never throws, so the network layer
// (http_server.h) only moves bytes.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "http_util.h"
#include "planet/tile_cache.h"

namespace planet::server {

/// The parts of a request the service reads. Absent headers are empty.
struct Request {
  std::string_view method;  ///< "GET", "HEAD", ... (case-sensitive, RFC 9110)
  std::string_view target;  ///< the request target as sent ("/tiles/0/1/0/1.png?v=..")
  std::string_view host;    ///< the Host header, for absolute URLs in /metadata
  std::string_view if_none_match, range, if_range;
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

  /// The body bytes (for HEAD too: what GET would send).
  std::string_view body() const;
};

/// Counters the service keeps, for /health.
struct ServiceStats {
  std::uint64_t requests = 0;
  std::uint64_t status_2xx = 0, status_304 = 0, status_4xx = 0, status_5xx = 0;
};

/// The HTTP face of one pyramid.
class TileService {
 public:
  /// Serves `cache`'s pyramid; `name` is the pyramid's path as given (shown
  /// in /metadata and /health).
  TileService(std::shared_ptr<const TileCache> cache, std::string name);

  /// The response to `request`. Thread-safe; never throws (a failure to read
  /// the store is a 500 with the reason).
  Response Handle(const Request& request) const;

  /// A JSON error response {"error": message, "status": status}.
  static Response Error(int status, const std::string& message);

  /// The short tag of this pyramid's manifest (8 hex digits) that tile URLs
  /// in /metadata carry as ?v=: a tile fetched with it is immutable.
  const std::string& version() const { return version_; }

  ServiceStats stats() const;

 private:
  Response Route(const Request& request) const;
  Response Tile(const Request& request, const Target& target) const;
  Response Metadata(const Request& request) const;
  Response Health() const;
  Response Sample(const Target& target) const;
  Response Profile(const Target& target) const;
  Response Index() const;

  std::shared_ptr<const TileCache> cache_;
  std::string name_;
  std::string version_;
  std::string manifest_json_;
  std::int64_t started_ = 0;
  mutable std::atomic<std::uint64_t> requests_{0}, s2xx_{0}, s304_{0}, s4xx_{0}, s5xx_{0};
};

}  // namespace planet::server
