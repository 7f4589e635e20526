// planet-tile serve: the network layer. An asynchronous HTTP/1.1 server
// (Boost.Beast on Boost.Asio) that hands each request to a TileService.
//
// Why asynchronous: a connection costs a socket and a few kilobytes, not a
// thread, so idle keep-alive clients and slow senders or readers cannot
// starve the workers; each has a deadline (header read, idle keep-alive,
// write) after which it is closed.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "tile_service.h"

namespace planet::server {

/// How the server listens and what it tolerates.
struct ServerOptions {
  std::string host = "127.0.0.1";  ///< address to bind (loopback by default)
  int port = 8080;                 ///< TCP port; 0 picks a free one
  int threads = 0;                 ///< worker threads; 0: the hardware's cores
  /// Seconds a client may take to send a whole request head, and to sit
  /// idle between keep-alive requests, before it is closed.
  int request_timeout_s = 10;
  /// Seconds a response may take to be read by the client.
  int write_timeout_s = 30;
  /// Open connections at most; past it new ones get 503 and are closed.
  int max_connections = 4096;
  /// Requests served on one connection before it is closed (keep-alive).
  int max_requests_per_connection = 10000;
  /// SO_REUSEPORT: several server processes may bind the same port, and the
  /// kernel spreads new connections over them (Linux).
  bool reuse_port = false;
  /// Where to write one line per request: "" (off), "-" (standard output)
  /// or a file, appended to (docs/server.md, "Access log").
  std::string access_log;
};

/// What the server counted, for the summary printed at exit.
struct ServerCounters {
  std::uint64_t connections = 0;  ///< accepted
  std::uint64_t refused = 0;      ///< turned away over max_connections
  std::uint64_t timeouts = 0;     ///< closed by a deadline
};

/// One listening server. Construct, then Run() on the calling thread.
class HttpServer {
 public:
  /// Binds host:port. Throws std::runtime_error naming the address and the
  /// reason when it cannot (bad address, port in use, no permission), and
  /// std::invalid_argument for options out of range.
  HttpServer(std::shared_ptr<const TileService> service, const ServerOptions& options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// The bound port (the chosen one when options.port was 0).
  int port() const;

  /// Serves until Stop() or SIGINT/SIGTERM (when `handle_signals`); then
  /// stops accepting, lets responses in progress finish (up to 2 s), closes
  /// every connection and returns.
  void Run(bool handle_signals);
  /// Asks Run() to return (any thread; idempotent).
  void Stop();

  ServerCounters counters() const;
  /// Open connections and the buffer memory they hold between requests.
  ConnectionStats connection_stats() const;

  /// The server's state (http_server.cc; public only so that its
  /// connection sessions can name it).
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace planet::server
