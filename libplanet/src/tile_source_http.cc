// TileSource over HTTP: a pyramid served by `planet-tile serve`
// (docs/server.md), read with Boost.Beast over keep-alive connections.
#include <libdeflate.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "planet/tile_source.h"
#include "planet/version.h"

namespace planet {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = boost::beast::http;
using tcp = asio::ip::tcp;

// The largest answer read: a tile is far smaller (TileStore's MaxTileBytes),
// metadata a few kilobytes.
constexpr std::uint64_t kMaxBodyBytes = 256ull << 20;

struct Url {
  std::string host, port, prefix;  // prefix: "" or "/path" without a trailing '/'
  std::string origin() const { return "http://" + host + (port == "80" ? "" : ":" + port); }
};

// http://host[:port][/prefix]; [v6] hosts in brackets. Throws InputError.
Url ParseUrl(const std::string& url) {
  const std::string scheme = "http://";
  if (url.rfind(scheme, 0) != 0) {
    throw InputError(url + ": not an http:// URL (https is not supported: serve it behind a "
                     "local proxy or read the pyramid's files)");
  }
  Url u;
  const std::size_t slash = url.find('/', scheme.size());
  std::string authority = url.substr(scheme.size(), slash == std::string::npos
                                                         ? std::string::npos
                                                         : slash - scheme.size());
  if (slash != std::string::npos) u.prefix = url.substr(slash);
  while (!u.prefix.empty() && u.prefix.back() == '/') u.prefix.pop_back();
  if (authority.find('@') != std::string::npos) {
    throw InputError(url + ": user names in URLs are not supported");
  }
  u.port = "80";
  if (!authority.empty() && authority.front() == '[') {
    const std::size_t close = authority.find(']');
    if (close == std::string::npos) throw InputError(url + ": unclosed '[' in the host");
    u.host = authority.substr(1, close - 1);
    if (close + 1 < authority.size()) {
      if (authority[close + 1] != ':') throw InputError(url + ": bad text after the host");
      u.port = authority.substr(close + 2);
    }
  } else {
    const std::size_t colon = authority.rfind(':');
    u.host = authority.substr(0, colon);
    if (colon != std::string::npos) u.port = authority.substr(colon + 1);
  }
  if (u.host.empty()) throw InputError(url + ": no host in the URL");
  if (u.port.empty() || u.port.size() > 5 ||
      u.port.find_first_not_of("0123456789") != std::string::npos || std::stoi(u.port) == 0 ||
      std::stoi(u.port) > 65535) {
    throw InputError(url + ": the port must be a number in 1..65535");
  }
  return u;
}

struct Answer {
  unsigned status = 0;
  std::vector<std::uint8_t> body;
};

// One keep-alive connection. Every operation runs asynchronously on its own
// io_context so that the stream's deadline (expires_after) bounds it.
class Connection {
 public:
  explicit Connection(const Url& url) : url_(url), stream_(ioc_) {}

  bool open() const { return stream_.socket().is_open(); }

  void Connect(double timeout_s) {
    beast::error_code ec;
    tcp::resolver resolver(ioc_);
    const auto endpoints = resolver.resolve(url_.host, url_.port, ec);
    if (ec) throw std::runtime_error("cannot resolve " + url_.host + ": " + ec.message());
    stream_.expires_after(Duration(timeout_s));
    stream_.async_connect(endpoints, [&](beast::error_code e, const tcp::endpoint&) { ec = e; });
    Run();
    if (ec) throw std::runtime_error("cannot connect: " + ec.message());
  }

  // Sends GET `target` and reads the answer. `*sent` says whether the
  // request went out (a keep-alive connection the server closed fails
  // before any answer: the caller retries on a new one).
  Answer Get(const std::string& target, double timeout_s, bool* got_bytes) {
    *got_bytes = false;
    http::request<http::empty_body> request{http::verb::get, target, 11};
    request.set(http::field::host, url_.port == "80" ? url_.host : url_.host + ":" + url_.port);
    request.set(http::field::user_agent, std::string("libplanet/") + kVersion);
    request.keep_alive(true);
    beast::error_code ec;
    stream_.expires_after(Duration(timeout_s));
    http::async_write(stream_, request, [&](beast::error_code e, std::size_t) { ec = e; });
    Run();
    if (ec) throw std::runtime_error("cannot send the request: " + ec.message());
    http::response_parser<http::vector_body<std::uint8_t>> parser;
    parser.body_limit(kMaxBodyBytes);
    std::size_t read = 0;
    http::async_read(stream_, buffer_, parser, [&](beast::error_code e, std::size_t n) {
      ec = e;
      read = n;
    });
    Run();
    *got_bytes = read > 0 || buffer_.size() > 0;
    if (ec) throw std::runtime_error("cannot read the answer: " + ec.message());
    Answer a;
    a.status = parser.get().result_int();
    a.body = std::move(parser.get().body());
    if (!parser.keep_alive()) Close();
    return a;
  }

  void Close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.close();
    buffer_.clear();
  }

 private:
  static std::chrono::steady_clock::duration Duration(double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(s));
  }
  void Run() {
    ioc_.restart();
    ioc_.run();
  }

  Url url_;
  asio::io_context ioc_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
};

// The connections of one server, shared by its generations.
class HttpClient {
 public:
  HttpClient(std::string url, Url parsed, HttpSourceOptions options)
      : url_(std::move(url)), parsed_(std::move(parsed)), options_(options) {}

  const std::string& url() const { return url_; }
  const Url& parsed() const { return parsed_; }

  // GET `target` (a path on the server). Throws std::runtime_error with the
  // reason when no answer comes.
  Answer Get(const std::string& target) {
    for (int attempt = 0;; ++attempt) {
      // The retry takes a new connection: the other idle ones may be as
      // stale as the one that failed (the server closes idle connections).
      std::unique_ptr<Connection> c = attempt == 0 ? Borrow() : std::make_unique<Connection>(parsed_);
      const bool reused = c->open();
      try {
        if (!reused) c->Connect(options_.connect_timeout_s);
        bool got_bytes = false;
        try {
          Answer a = c->Get(target, options_.request_timeout_s, &got_bytes);
          Return(std::move(c));
          return a;
        } catch (const std::exception&) {
          // A reused connection that the server had closed: once more on a
          // new one.
          if (reused && !got_bytes && attempt == 0) continue;
          throw;
        }
      } catch (const std::exception& e) {
        throw std::runtime_error(parsed_.origin() + target + ": " + e.what());
      }
    }
  }

 private:
  std::unique_ptr<Connection> Borrow() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!idle_.empty()) {
        std::unique_ptr<Connection> c = std::move(idle_.back());
        idle_.pop_back();
        return c;
      }
    }
    return std::make_unique<Connection>(parsed_);
  }
  void Return(std::unique_ptr<Connection> c) {
    if (!c->open()) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (static_cast<int>(idle_.size()) < options_.max_idle_connections) {
      idle_.push_back(std::move(c));
    }
  }

  std::string url_;
  Url parsed_;
  HttpSourceOptions options_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Connection>> idle_;
};

struct Metadata {
  PyramidManifest manifest;
  std::string version;
  std::string tile_template;  // a path on the server, with ?v= of the version
};

Metadata ReadMetadata(HttpClient& client) {
  const std::string target = client.parsed().prefix + "/metadata";
  const std::string what = client.parsed().origin() + target;
  Answer a;
  try {
    a = client.Get(target);
  } catch (const std::exception& e) {
    throw InputError(client.url() + ": cannot reach the server (" + e.what() + ")");
  }
  if (a.status != 200) throw InputError(what + ": HTTP status " + std::to_string(a.status));
  const nlohmann::json j = nlohmann::json::parse(a.body.begin(), a.body.end(), nullptr, false);
  // "tiles": a URL template, or TileJSON's list of them (the first is used).
  std::string tiles;
  if (j.is_object() && j.contains("tiles")) {
    const nlohmann::json& t = j["tiles"];
    if (t.is_string()) tiles = t.get<std::string>();
    if (t.is_array() && !t.empty() && t[0].is_string()) tiles = t[0].get<std::string>();
  }
  if (tiles.empty() || !j.contains("manifest") || !j["manifest"].is_object()) {
    throw InputError(what + ": not a planet-tile serve metadata object (want a \"manifest\" "
                     "object and a \"tiles\" URL template)");
  }
  Metadata m;
  m.manifest = PyramidManifest::FromJson(j["manifest"].dump(), what);
  if (j.contains("version") && j["version"].is_string()) m.version = j["version"].get<std::string>();
  // Absolute (on this server only: one source reads one server) or a path.
  const std::string origin = client.parsed().origin();
  if (tiles.rfind("http://", 0) == 0) {
    const Url t = ParseUrl(tiles.substr(0, tiles.find('{')));
    if (t.host != client.parsed().host || t.port != client.parsed().port) {
      throw InputError(what + ": its tiles are on another server (" + tiles + ")");
    }
    const std::size_t path = tiles.find('/', 7);
    tiles = path == std::string::npos ? "/" : tiles.substr(path);
  } else if (tiles.front() != '/') {
    tiles = client.parsed().prefix + "/" + tiles;
  }
  if (!m.version.empty() && tiles.find("v=") == std::string::npos) {
    tiles += (tiles.find('?') == std::string::npos ? "?v=" : "&v=") + m.version;
  }
  m.tile_template = tiles;
  return m;
}

class HttpGeneration final : public PyramidGeneration {
 public:
  HttpGeneration(std::shared_ptr<HttpClient> client, Metadata m)
      : PyramidGeneration(std::move(m.manifest), m.version),
        client_(std::move(client)),
        template_(std::move(m.tile_template)) {}

  std::optional<StoredBytes> Read(const TileKey& tile) const override {
    const std::string target = ExpandTileUrlTemplate(template_, tile);
    const std::string what = client_->parsed().origin() + target;
    Answer a;
    try {
      a = client_->Get(target);
    } catch (const std::exception& e) {
      throw TileReadError(TileReadError::Kind::kUnavailable, e.what());
    }
    if (a.status == 200) {
      StoredBytes s;
      s.crc32 = static_cast<std::uint32_t>(libdeflate_crc32(0, a.body.data(), a.body.size()));
      s.bytes = std::move(a.body);
      return s;
    }
    if (a.status == 404) {
      // The server names its current version when it no longer serves ours.
      const nlohmann::json j = nlohmann::json::parse(a.body.begin(), a.body.end(), nullptr, false);
      if (j.is_object() && j.contains("current_version")) {
        throw TileReadError(TileReadError::Kind::kUnavailable,
                            what + ": the server no longer serves version " + version() +
                                " of the pyramid (now " + j["current_version"].dump() + ")");
      }
      return std::nullopt;
    }
    const TileReadError::Kind kind = a.status == 503 || a.status == 429
                                         ? TileReadError::Kind::kUnavailable
                                         : TileReadError::Kind::kCorrupt;
    throw TileReadError(kind, what + ": HTTP status " + std::to_string(a.status));
  }

 private:
  std::shared_ptr<HttpClient> client_;
  std::string template_;
};

class HttpSource final : public TileSource {
 public:
  HttpSource(const std::string& url, const HttpSourceOptions& options) : url_(url) {
    if (!(options.connect_timeout_s > 0) || !(options.request_timeout_s > 0) ||
        options.max_idle_connections < 0) {
      throw std::invalid_argument("HttpSourceOptions: timeouts must be > 0 seconds and "
                                  "max_idle_connections >= 0");
    }
    client_ = std::make_shared<HttpClient>(url, ParseUrl(url), options);
    current_ = std::make_shared<HttpGeneration>(client_, ReadMetadata(*client_));
  }

  const std::string& name() const override { return url_; }

  std::shared_ptr<const PyramidGeneration> current() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return current_;
  }

  bool Refresh() override {
    Metadata m = ReadMetadata(*client_);
    std::lock_guard<std::mutex> lock(mutex_);
    if (m.version == current_->version()) return false;
    current_ = std::make_shared<HttpGeneration>(client_, std::move(m));
    return true;
  }

 private:
  std::string url_;
  std::shared_ptr<HttpClient> client_;
  mutable std::mutex mutex_;
  std::shared_ptr<const PyramidGeneration> current_;
};

}  // namespace

std::shared_ptr<TileSource> OpenHttpSource(const std::string& url,
                                           const HttpSourceOptions& options) {
  return std::make_shared<HttpSource>(url, options);
}

}  // namespace planet
