// A soak of `planet-tile serve` (docs/reliability.md): for a given time,
// several concurrent scripted clients send a mix of valid, invalid and
// malicious requests (each with the status docs/server.md prescribes),
// slow clients trickle request heads, and wrk (when given) loads the tile
// and sample endpoints; the server's resident memory is sampled all along.
// It passes when every response had the right status, wrk saw no error,
// memory stayed flat after the warm-up, and the server still answers
// /health and stops cleanly on SIGTERM. Prints a summary (and writes it as
// JSON with --json FILE).
//
//   serve_soak [--seconds 12] [--clients 4] [--wrk PATH] [--json FILE]
//              [--work DIR] [--threads 2]
#include <fcntl.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "cli_test_util.h"
#include "http_test_client.h"

namespace {

namespace fs = std::filesystem;
using planet::testing::Client;
using planet::testing::Clock;
using planet::testing::Get;
using planet::testing::ServerProcess;

struct Options {
  double seconds = 12;
  int clients = 4;
  int threads = 2;
  std::string wrk;
  std::string json;
  fs::path work = fs::temp_directory_path() / ("planet_serve_soak_" + std::to_string(getpid()));
};

// One kind of request the scripted clients send, and what must come back.
struct Probe {
  std::string name;
  std::string bytes;   // the request as sent
  int status;          // the status that must come back; 0: the server closes without one
  bool fresh = false;  // on a connection of its own (the server closes it after)
  bool head = false;   // a HEAD: no body follows
};

// The resident set of process `pid`, bytes (0 if it is gone).
std::size_t ResidentBytes(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/statm");
  std::size_t pages = 0, resident = 0;
  in >> pages >> resident;
  return resident * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

struct Tally {
  std::mutex mutex;
  std::map<std::string, std::uint64_t> sent;  // by probe name
  std::uint64_t wrong = 0;
  std::vector<std::string> examples;  // the first wrong answers
  void Count(const Probe& p, int got) {
    std::lock_guard lock(mutex);
    ++sent[p.name];
    if (got == p.status) return;
    ++wrong;
    if (examples.size() < 10) {
      examples.push_back(p.name + ": expected " + std::to_string(p.status) + ", got " +
                         std::to_string(got));
    }
  }
};

std::vector<Probe> Probes(const std::string& etag) {
  std::vector<Probe> p;
  auto add = [&](std::string name, std::string bytes, int status, bool fresh = false,
                 bool head = false) {
    p.push_back({std::move(name), std::move(bytes), status, fresh, head});
  };
  // Valid.
  add("tile", Get("/tiles/0/2/1/3.f32s"), 200);
  add("tile level 0", Get("/tiles/5/0/0/0.f32s"), 200);
  add("tile 304", Get("/tiles/4/1/1/0.f32s", "If-None-Match: " + etag + "\r\n"), 304);
  add("tile range", Get("/tiles/4/1/1/0.f32s", "Range: bytes=10-99\r\n"), 206);
  add("tile head", "HEAD /tiles/2/2/3/0.f32s HTTP/1.1\r\nHost: x\r\n\r\n", 200, false, true);
  add("options", "OPTIONS /tiles/0/0/0/0.f32s HTTP/1.1\r\nHost: x\r\n\r\n", 204);
  add("sample", Get("/sample?lat=27.988&lon=86.925"), 200);
  add("sample points", Get("/sample?points=0,0;10,20;-89.5,359;45,-170&level=1"), 200);
  add("profile", Get("/profile?from=0,-30&to=10,30&n=200"), 200);
  add("metadata", Get("/metadata"), 200);
  add("health", Get("/health"), 200);
  // Invalid: answered on the same connection.
  add("range past the end", Get("/tiles/0/0/0/0.f32s", "Range: bytes=99999999-\r\n"), 416);
  add("bad face", Get("/tiles/9/0/0/0.f32s"), 404);
  add("level the pyramid lacks", Get("/tiles/0/7/0/0.f32s"), 404);
  add("x outside the level", Get("/tiles/0/1/2/0.f32s"), 404);
  add("wrong extension", Get("/tiles/0/0/0/0.png"), 404);
  add("not a number", Get("/tiles/0/a/0/0.f32s"), 400);
  add("latitude 91", Get("/sample?lat=91&lon=0"), 400);
  add("infinite number", Get("/sample?lat=1e999&lon=0"), 400);
  add("parameter twice", Get("/sample?lat=1&lat=2&lon=0"), 400);
  add("unknown parameter", Get("/profile?from=0,0&to=1,1&evil=1"), 400);
  add("too many points", Get("/profile?from=0,0&to=1,1&n=100000"), 400);
  std::string many = "/sample?lat=1&lon=2";
  for (int k = 0; k < 20; ++k) many += "&x" + std::to_string(k) + "=1";
  add("17+ parameters", Get(many), 400);
  add("unknown endpoint", Get("/admin"), 404);
  add("not UTF-8", Get("/%ff%fe"), 404);
  add("method", "DELETE /tiles/0/0/0/0.f32s HTTP/1.1\r\nHost: x\r\n\r\n", 405);
  // Malicious: traversal, smuggling, oversized and garbage requests.
  add("traversal", Get("/tiles/../manifest.json"), 400);
  add("encoded traversal", Get("/%2e%2e/%2e%2e/etc/passwd"), 400);
  add("encoded slash", Get("/tiles/0%2f0%2f0%2f0"), 400);
  add("NUL", Get("/tiles/0/0/0/0%00.f32s"), 400);
  add("absolute form", Get("http://evil/../../etc/passwd"), 400);
  add("long target", Get("/tiles/" + std::string(3000, '0')), 414);
  add("huge head", Get("/health", "X-Big: " + std::string(9000, 'a') + "\r\n"), 431, true);
  add("huge body", "POST /health HTTP/1.1\r\nHost: x\r\nContent-Length: 1000000\r\n\r\n", 413, true);
  add("not HTTP", "THIS IS NOT HTTP\r\n\r\n", 400, true);
  static const char kGarbage[] = "\x01\x02\x03 \xff\xfe /x HTTP/1.1\r\n\r\n";
  add("binary garbage", std::string(kGarbage, sizeof kGarbage - 1), 400, true);
  add("two content lengths",
      "POST /health HTTP/1.1\r\nHost: x\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\n", 400,
      true);
  // Framing (RFC 9112): answered, then closed.
  add("final coding not chunked",
      "POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked, identity\r\n\r\n"
      "GET /metadata HTTP/1.1\r\nHost: x\r\n\r\n", 400, true);
  add("unsupported coding",
      "POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n\r\n", 501, true);
  add("TE on HTTP/1.0", "POST /health HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n", 400,
      true);
  add("no Host", "GET /health HTTP/1.1\r\n\r\n", 400, true);
  add("two Hosts", "GET /health HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n", 400, true);
  add("half a request, then close", "GET /tiles/0/0/0/0.f32s HTTP/1.1\r\nHost:", 0, true);
  return p;
}

// One scripted client: random probes on a keep-alive connection until the
// deadline, fresh connections for the probes that close theirs, and now and
// then a pipelined burst.
void ScriptedClient(int port, const std::vector<Probe>& probes, Clock::time_point deadline,
                    unsigned seed, Tally& tally) {
  std::mt19937 rng(seed);
  std::unique_ptr<Client> conn;
  while (Clock::now() < deadline) {
    if (!conn || !conn->ok()) conn = std::make_unique<Client>(port);
    if (rng() % 40 == 0) {
      // Pipelined: ten valid requests in one write, answered in order.
      std::string burst;
      for (int k = 0; k < 10; ++k) burst += probes[k % 11].bytes;
      if (!conn->Send(burst)) {
        conn.reset();
        continue;
      }
      for (int k = 0; k < 10 && conn; ++k) {
        const Probe& p = probes[k % 11];
        Client::Reply r = conn->ReadReply(p.head);
        tally.Count({"pipelined " + p.name, "", p.status}, r.status);
        // The server ends a connection after --max-requests (10000) requests.
        if (r.status == 0 || r.headers["connection"] == "close") conn.reset();
      }
      continue;
    }
    const Probe& p = probes[rng() % probes.size()];
    if (p.fresh) {
      Client c(port);
      c.Send(p.bytes);
      if (p.status == 0) {
        // Closed by us mid-request: nothing must come back, nothing break.
        tally.Count(p, 0);
        continue;
      }
      tally.Count(p, c.ReadReply(p.head).status);
      continue;
    }
    if (!conn->Send(p.bytes)) {
      conn.reset();
      continue;
    }
    Client::Reply r = conn->ReadReply(p.head);
    tally.Count(p, r.status);
    if (r.status == 0 || r.headers["connection"] == "close") conn.reset();
  }
}

// Clients that send a request head and then one more byte every 300 ms,
// slower than the server's deadline allows: each must be closed without an
// answer.
void TricklingClient(int port, Clock::time_point deadline, Tally& tally) {
  const Probe trickle{"trickling head", "", 0};
  while (Clock::now() < deadline) {
    Client c(port);
    bool open = c.Send("GET /health HTTP/1.1\r\nHost: x\r\nX-Slow: ");
    while (open && Clock::now() < deadline) open = c.Send("a") && c.ReadFor(300);
    if (!open) tally.Count(trickle, c.ReadReply(false, 10).status);  // closed: no reply
  }
}

struct WrkResult {
  bool ran = false;
  std::uint64_t requests = 0, non_2xx_3xx = 0, socket_errors = 0;
  double requests_per_s = 0;
  std::string output;
};

WrkResult RunWrk(const Options& o, int port, double seconds) {
  WrkResult w;
  if (o.wrk.empty()) return w;
  const fs::path script = o.work / "mix.lua";
  std::ofstream(script) << R"(-- tiles of every level, samples and profiles
local paths = {"/sample?lat=10&lon=20", "/profile?from=0,0&to=5,5&n=50", "/health"}
for face = 0, 5 do
  for level = 0, 2 do
    local n = 2 ^ level
    for x = 0, n - 1 do
      for y = 0, n - 1 do
        paths[#paths + 1] = string.format("/tiles/%d/%d/%d/%d.f32s", face, level, x, y)
      end
    end
  end
end
math.randomseed(7)
request = function() return wrk.format("GET", paths[math.random(#paths)]) end
)";
  const auto r = planet::testing::RunProgram(
      o.wrk, {"-t", "1", "-c", "8", "-d", std::to_string(static_cast<int>(seconds)) + "s",
              "--timeout", "10s", "-s", script.string(), "http://127.0.0.1:" + std::to_string(port) + "/"});
  w.ran = r.status == 0;
  w.output = r.out + r.err;
  auto number_after = [&](const std::string& label) -> double {
    const std::size_t at = w.output.find(label);
    return at == std::string::npos ? 0 : std::atof(w.output.c_str() + at + label.size());
  };
  const std::size_t in = w.output.find(" requests in ");
  if (in != std::string::npos) {
    std::size_t start = w.output.rfind('\n', in);
    start = start == std::string::npos ? 0 : start + 1;
    w.requests = std::strtoull(w.output.c_str() + start, nullptr, 10);
  }
  w.requests_per_s = number_after("Requests/sec:");
  w.non_2xx_3xx = static_cast<std::uint64_t>(number_after("Non-2xx or 3xx responses:"));
  const std::size_t se = w.output.find("Socket errors:");
  if (se != std::string::npos) {
    for (const char* label : {"connect ", "read ", "write ", "timeout "}) {
      const std::size_t at = w.output.find(label, se);
      if (at != std::string::npos) w.socket_errors += std::strtoull(w.output.c_str() + at + std::strlen(label), nullptr, 10);
    }
  }
  return w;
}

int Run(const Options& o) {
  fs::create_directories(o.work);
  const std::string pyramid = (o.work / "egm96").string();
  if (!fs::exists(pyramid + "/manifest.json")) {
    const auto b = planet::testing::RunPlanetTile({"build", PLANET_DATA_DIR "/egm96_15.tif", "-o",
                                                   pyramid, "--tile-size", "64", "--max-level", "2",
                                                   "--force"});
    if (b.status != 0) {
      std::fprintf(stderr, "serve_soak: cannot build the pyramid: %s", b.err.c_str());
      return 1;
    }
  }
  // Sanitizer builds: keep ASan's quarantine of freed memory small, so that
  // resident memory measures the server and not the quarantine filling up.
  const char* asan = std::getenv("ASAN_OPTIONS");
  setenv("ASAN_OPTIONS", (std::string(asan ? asan : "") + ":quarantine_size_mb=16").c_str(), 1);
  ServerProcess server({pyramid, "--port", "0", "--threads", std::to_string(o.threads),
                        "--timeout", "2", "--cache-mb", "64"});
  if (server.port() <= 0) {
    std::fprintf(stderr, "serve_soak: the server did not start: %s\n", server.output().c_str());
    return 1;
  }
  const int port = server.port();
  const std::string etag = planet::testing::Fetch(port, "/tiles/4/1/1/0.f32s").headers["etag"];
  const std::vector<Probe> probes = Probes(etag);

  const auto start = Clock::now();
  const auto deadline = start + std::chrono::milliseconds(static_cast<long>(o.seconds * 1000));
  Tally tally;
  std::vector<std::thread> threads;
  for (int k = 0; k < o.clients; ++k) {
    threads.emplace_back(ScriptedClient, port, std::cref(probes), deadline, 1234u + k, std::ref(tally));
  }
  for (int k = 0; k < 2; ++k) threads.emplace_back(TricklingClient, port, deadline, std::ref(tally));
  WrkResult wrk;
  std::thread wrk_thread([&] { wrk = RunWrk(o, port, o.seconds); });
  // Resident memory every 100 ms.
  std::vector<std::pair<double, std::size_t>> rss;
  while (Clock::now() < deadline) {
    rss.emplace_back(std::chrono::duration<double>(Clock::now() - start).count(),
                     ResidentBytes(server.pid()));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  for (auto& t : threads) t.join();
  wrk_thread.join();

  // Still answering, and its counters agree.
  const auto health = planet::testing::Fetch(port, "/health");
  const bool healthy = health.status == 200 && nlohmann::json::accept(health.body) &&
                       nlohmann::json::parse(health.body)["status"] == "ok";
  const std::size_t final_rss = ResidentBytes(server.pid());
  const int stopped = server.Stop();

  // Flat memory: the largest resident size of the last quarter against that
  // of the second (after the warm-up: cache filled, threads started).
  auto peak = [&](double from, double to) {
    std::size_t m = 0;
    for (const auto& [t, b] : rss) {
      if (t >= from * o.seconds && t < to * o.seconds) m = std::max(m, b);
    }
    return m;
  };
  const std::size_t warm = peak(0.25, 0.5), late = peak(0.75, 1.01);
  const bool flat = late <= warm + std::max<std::size_t>(warm / 10, std::size_t(8) << 20);

  std::uint64_t scripted = 0;
  for (const auto& [name, n] : tally.sent) scripted += n;
  const bool wrk_ok = o.wrk.empty() || (wrk.ran && wrk.non_2xx_3xx == 0 && wrk.socket_errors == 0 && wrk.requests > 0);
  const bool ok = tally.wrong == 0 && wrk_ok && flat && healthy && stopped == 0 &&
                  tally.sent["trickling head"] > 0 && scripted > 0;

  nlohmann::ordered_json j;
  j["seconds"] = o.seconds;
  j["scripted_clients"] = o.clients;
  j["scripted_requests"] = scripted;
  j["probe_kinds"] = tally.sent.size();
  j["wrong_status"] = tally.wrong;
  j["wrong_examples"] = tally.examples;
  j["requests_by_kind"] = tally.sent;
  j["wrk"] = {{"ran", wrk.ran}, {"requests", wrk.requests}, {"requests_per_s", wrk.requests_per_s},
              {"non_2xx_3xx", wrk.non_2xx_3xx}, {"socket_errors", wrk.socket_errors}};
  j["rss_mb"] = {{"warm", warm / 1048576.0}, {"late", late / 1048576.0},
                 {"final", final_rss / 1048576.0}};
  j["memory_flat"] = flat;
  j["health_after"] = healthy;
  j["exit_status"] = stopped;
  std::string last = server.output();
  while (!last.empty() && last.back() == '\n') last.pop_back();
  j["server_summary"] = last.substr(last.rfind('\n') == std::string::npos ? 0 : last.rfind('\n') + 1);
  j["ok"] = ok;
  const std::string text = j.dump(2);
  std::printf("%s\n", text.c_str());
  if (!o.wrk.empty() && !wrk_ok) std::printf("wrk output:\n%s\n", wrk.output.c_str());
  if (!o.json.empty()) std::ofstream(o.json) << text << "\n";
  std::error_code ec;
  fs::remove_all(o.work, ec);
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string flag = argv[k], value = argv[k + 1];
    if (flag == "--seconds") o.seconds = std::atof(value.c_str());
    else if (flag == "--clients") o.clients = std::atoi(value.c_str());
    else if (flag == "--threads") o.threads = std::atoi(value.c_str());
    else if (flag == "--wrk") o.wrk = value;
    else if (flag == "--json") o.json = value;
    else if (flag == "--work") o.work = value;
    else {
      std::fprintf(stderr, "serve_soak: unknown option %s\n", flag.c_str());
      return 2;
    }
  }
  if (argc % 2 == 0 || o.seconds < 4 || o.clients < 1) {
    std::fprintf(stderr,
                 "usage: serve_soak [--seconds S >= 4] [--clients N] [--threads T] [--wrk PATH] "
                 "[--json FILE] [--work DIR]\n");
    return 2;
  }
  return Run(o);
}
