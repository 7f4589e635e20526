// planet-tile serve: a pyramid over HTTP (docs/server.md).
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "cli_util.h"
#include "planet/store.h"
#include "planet/tile_cache.h"
#include "server/http_server.h"
#include "server/tile_service.h"

namespace planet::cli {
namespace {

struct ServeOptions {
  std::string pyramid;
  server::ServerOptions server;
  int cache_mb = 256;
};

int RunServe(const ServeOptions& o) {
  // Open (and so check) the pyramid before binding: a missing or corrupt
  // one fails here with the store's message.
  std::shared_ptr<const TileStore> store = TileStore::Open(o.pyramid);
  if (o.cache_mb < 0 || o.cache_mb > (1 << 20)) {
    throw UsageError("--cache-mb " + std::to_string(o.cache_mb) + " is outside 0..1048576");
  }
  auto cache = std::make_shared<const TileCache>(
      store, static_cast<std::size_t>(o.cache_mb) * 1024 * 1024);
  auto service = std::make_shared<const server::TileService>(cache, o.pyramid);
  server::HttpServer http(service, o.server);
  const PyramidManifest& m = store->manifest();
  const server::ServerOptions& so = o.server;
  std::printf("planet-tile serve: http://%s:%d/ serving %s (%s %s, levels %d..%d, %llu tiles) "
              "with %d threads, %d MiB tile cache\n",
              so.host.find(':') == std::string::npos ? so.host.c_str()
                                                     : ("[" + so.host + "]").c_str(),
              http.port(), o.pyramid.c_str(), StoreFormatName(store->format()), m.kind.c_str(),
              m.min_level, m.max_level, static_cast<unsigned long long>(m.total_tiles()),
              so.threads > 0 ? so.threads : static_cast<int>(std::thread::hardware_concurrency()),
              o.cache_mb);
  std::fflush(stdout);
  http.Run(true);
  const server::ServiceStats s = service->stats();
  const server::ServerCounters c = http.counters();
  std::printf("planet-tile serve: stopped after %llu requests on %llu connections (%llu 2xx, "
              "%llu 304, %llu 4xx, %llu 5xx; %llu refused, %llu timed out)\n",
              static_cast<unsigned long long>(s.requests),
              static_cast<unsigned long long>(c.connections),
              static_cast<unsigned long long>(s.status_2xx),
              static_cast<unsigned long long>(s.status_304),
              static_cast<unsigned long long>(s.status_4xx),
              static_cast<unsigned long long>(s.status_5xx),
              static_cast<unsigned long long>(c.refused),
              static_cast<unsigned long long>(c.timeouts));
  return 0;
}

}  // namespace

void AddServeCommand(CLI::App& app, Runner& run) {
  auto opts = std::make_shared<ServeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "serve", "Serve a pyramid over HTTP: tiles, metadata, samples, profiles (docs/server.md)");
  cmd->add_option("pyramid", opts->pyramid, "Pyramid directory or archive")->required();
  cmd->add_option("--host", opts->server.host, "Address to listen on (default 127.0.0.1)");
  cmd->add_option("--port", opts->server.port, "TCP port (default 8080; 0 picks a free one)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--threads", opts->server.threads, "Worker threads (default: the cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--cache-mb", opts->cache_mb, "Tile cache budget in MiB (default 256)")
      ->check(CLI::Range(0, 1 << 20));
  cmd->add_option("--timeout", opts->server.request_timeout_s,
                  "Seconds a client may idle or take to send a request (default 10)")
      ->check(CLI::Range(1, 3600));
  cmd->add_option("--max-connections", opts->server.max_connections,
                  "Open connections at most; more get 503 (default 4096)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--reuse-port", opts->server.reuse_port,
               "Let several serve processes share the port (SO_REUSEPORT)");
  cmd->callback([opts, &run] { run = [opts] { return RunServe(*opts); }; });
}

}  // namespace planet::cli
