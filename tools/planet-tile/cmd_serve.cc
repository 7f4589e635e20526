// planet-tile serve: a pyramid over HTTP (docs/server.md).
#include <malloc.h>

#include <chrono>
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
  std::string public_url;
};

// How often the server looks for a new generation of its pyramid.
constexpr std::chrono::milliseconds kWatchPeriod{500};

int RunServe(const ServeOptions& o) {
  // Open (and so check) the pyramid before binding: a missing or corrupt
  // one fails here with the store's message.
  std::shared_ptr<const TileStore> store = TileStore::Open(o.pyramid);
  if (o.cache_mb < 0 || o.cache_mb > (1 << 20)) {
    throw UsageError("--cache-mb " + std::to_string(o.cache_mb) + " is outside 0..1048576");
  }
  // Large response buffers (a 10,000-point profile is ~2 MB of JSON) from
  // their own mappings, returned to the system when freed: glibc's dynamic
  // threshold would move them into the heap after the first, where freed
  // memory stays with the process (docs/server.md, "Memory").
  mallopt(M_MMAP_THRESHOLD, 256 * 1024);
  server::ServiceOptions so;
  so.cache_bytes = static_cast<std::size_t>(o.cache_mb) * 1024 * 1024;
  so.public_url = o.public_url;
  std::shared_ptr<server::TileService> service;
  try {
    service = std::make_shared<server::TileService>(store, o.pyramid, so);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--public-url: ") + e.what());
  }
  server::HttpServer http(service, o.server);
  service->set_connection_stats([&http] { return http.connection_stats(); });
  service->Watch(kWatchPeriod);
  const PyramidManifest& m = store->manifest();
  const server::ServerOptions& sv = o.server;
  std::printf("planet-tile serve: http://%s:%d/ serving %s (%s %s, levels %d..%d, %llu tiles) "
              "with %d threads, %d MiB tile cache\n",
              sv.host.find(':') == std::string::npos ? sv.host.c_str()
                                                     : ("[" + sv.host + "]").c_str(),
              http.port(), o.pyramid.c_str(), StoreFormatName(store->format()), m.kind.c_str(),
              m.min_level, m.max_level, static_cast<unsigned long long>(m.total_tiles()),
              sv.threads > 0 ? sv.threads : static_cast<int>(std::thread::hardware_concurrency()),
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
  cmd->add_option("--public-url", opts->public_url,
                  "The URL clients reach this server at, for /metadata's tile URLs "
                  "(default: root-relative URLs)");
  cmd->add_option("--access-log", opts->server.access_log,
                  "Write one line per request to FILE (appended), or - for standard output");
  cmd->callback([opts, &run] { run = [opts] { return RunServe(*opts); }; });
}

}  // namespace planet::cli
