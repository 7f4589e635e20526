// `planet-tile serve` end to end: the real process on a free loopback port,
// spoken to over raw sockets (so that malformed, hostile, idle and slow
// clients can be played exactly), stopped by SIGTERM.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_test_util.h"
#include "planet/version.h"
#include "http_test_client.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

using testing::Client;
using testing::Fetch;
using testing::Get;
using testing::ServerProcess;

std::string ReadFile(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

class ServeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("planet_cli_serve_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    pyramid_ = (dir_ / "etopo").string();
    const auto r = testing::RunProgram(
        PLANET_TILE_PATH, {"build", std::string(PLANET_DATA_DIR) + "/etopo5.tif", "-o", pyramid_,
                           "--tile-size", "64", "--max-level", "2"});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
  static std::string pyramid_;
};
fs::path ServeTest::dir_;
std::string ServeTest::pyramid_;

TEST_F(ServeTest, ServesEveryEndpointAndStopsCleanlyOnSigterm) {
  ServerProcess server({pyramid_, "--port", "0", "--threads", "2"});
  ASSERT_GT(server.port(), 0) << server.output();
  EXPECT_NE(server.output().find("serving " + pyramid_ + " (directory elevation, levels 0..2"),
            std::string::npos)
      << server.output();
  const int port = server.port();

  Client::Reply r = Fetch(port, "/health");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["status"], "ok");
  EXPECT_EQ(json::parse(r.body)["version"], kVersion);
  EXPECT_EQ(r.headers["server"], std::string("planet-tile/") + kVersion);
  EXPECT_EQ(r.headers["access-control-allow-origin"], "*");
  EXPECT_FALSE(r.headers["date"].empty());

  r = Fetch(port, "/metadata");
  ASSERT_EQ(r.status, 200);
  const json meta = json::parse(r.body);
  EXPECT_EQ(meta["manifest"], json::parse(ReadFile(fs::path(pyramid_) / "manifest.json")));
  const std::string tmpl = meta["tiles"][0];
  EXPECT_EQ(tmpl.rfind("/tiles/{face}/{level}/{x}/{y}.f32s?v=", 0), 0u) << tmpl;

  // A tile: the file's bytes; again with its ETag: 304; a range: 206.
  const std::string file = ReadFile(fs::path(pyramid_) / "tiles/4/2/1/3.f32s");
  r = Fetch(port, "/tiles/4/2/1/3.f32s");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, file);
  EXPECT_EQ(r.headers["content-type"], "application/octet-stream");
  const std::string etag = r.headers["etag"];
  ASSERT_FALSE(etag.empty());
  r = Fetch(port, "/tiles/4/2/1/3.f32s", "If-None-Match: " + etag + "\r\n");
  EXPECT_EQ(r.status, 304);
  EXPECT_TRUE(r.body.empty());
  r = Fetch(port, "/tiles/4/2/1/3.f32s", "Range: bytes=100-199\r\n");
  EXPECT_EQ(r.status, 206);
  EXPECT_EQ(r.body, file.substr(100, 100));
  EXPECT_EQ(r.headers["content-range"], "bytes 100-199/" + std::to_string(file.size()));
  {
    Client c(port);
    c.Send("HEAD /tiles/4/2/1/3.f32s HTTP/1.1\r\nHost: x\r\n\r\n");
    r = c.ReadReply(true);
    EXPECT_EQ(r.status, 200);
    EXPECT_EQ(r.headers["content-length"], std::to_string(file.size()));
  }

  r = Fetch(port, "/sample?lat=27.988&lon=86.925");
  ASSERT_EQ(r.status, 200);
  EXPECT_GT(json::parse(r.body)["value"].get<double>(), 3000);  // the Himalaya
  r = Fetch(port, "/profile?from=0,-30&to=0,30&n=7");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["points"].size(), 7u);

  // Every error is JSON with its status.
  const std::pair<std::string, int> errors[] = {
      {"/tiles/0/0/0/zz.f32s", 400}, {"/tiles/0/9/0/0.f32s", 404}, {"/tiles/7/0/0/0.f32s", 404},
      {"/tiles/0/0/0/0", 400}, {"/tiles/0/0/0/-0.f32s", 400}, {"/tiles/0/0/00/0.f32s", 400},
      {"/sample?lat=x&lon=0", 400}, {"/nowhere", 404},
  };
  for (const auto& [target, status] : errors) {
    r = Fetch(port, target);
    EXPECT_EQ(r.status, status) << target;
    EXPECT_EQ(json::parse(r.body)["status"], status) << target;
  }
  {
    Client c(port);
    c.Send("DELETE /tiles/0/0/0/0.f32s HTTP/1.1\r\nHost: x\r\n\r\n");
    r = c.ReadReply();
    EXPECT_EQ(r.status, 405);
    EXPECT_EQ(r.headers["allow"], "GET, HEAD, OPTIONS");
  }

  EXPECT_EQ(server.Stop(), 0);
  EXPECT_NE(server.output().find("planet-tile serve: stopped after"), std::string::npos)
      << server.output();
}

TEST_F(ServeTest, NothingOutsideThePyramidCanBeRead) {
  ServerProcess server({pyramid_, "--port", "0"});
  ASSERT_GT(server.port(), 0);
  const char* attacks[] = {
      "/tiles/../manifest.json",      "/tiles/0/0/0/../../../manifest.json",
      "/%2e%2e/%2e%2e/etc/passwd",    "/tiles/0%2f0%2f0%2f0",
      "/tiles/..%5c..%5cmanifest.json", "/tiles/0/0/0/0%00.f32s",
      "//etc/passwd",                 "/tiles/0/0/0/0.f32s/../../../../etc/passwd",
  };
  for (const char* target : attacks) {
    const Client::Reply r = Fetch(server.port(), target);
    EXPECT_EQ(r.status, 400) << target;
    EXPECT_EQ(r.body.find("\"format_version\""), std::string::npos) << target;
  }
  // Absolute-form and asterisk targets are not paths of this server.
  EXPECT_EQ(Fetch(server.port(), "http://evil/../../etc/passwd").status, 400);
  // A target longer than 2048 bytes: 414; a head over 8 KiB: 431; garbage: 400.
  EXPECT_EQ(Fetch(server.port(), "/tiles/" + std::string(3000, '0')).status, 414);
  EXPECT_EQ(Fetch(server.port(), "/health", "X-Big: " + std::string(9000, 'a') + "\r\n").status,
            431);
  {
    Client c(server.port());
    c.Send("THIS IS NOT HTTP\r\n\r\n");
    EXPECT_EQ(c.ReadReply().status, 400);
  }
  EXPECT_EQ(Fetch(server.port(), "/health").status, 200);  // still serving
}

TEST_F(ServeTest, KeepAlivePipeliningAndConcurrentClients) {
  ServerProcess server({pyramid_, "--port", "0", "--threads", "2"});
  ASSERT_GT(server.port(), 0);
  {
    // Three requests in one write, answered in order on one connection.
    Client c(server.port());
    c.Send(Get("/tiles/0/0/0/0.f32s") + Get("/health") + Get("/tiles/0/1/1/1.f32s"));
    EXPECT_EQ(c.ReadReply().body, ReadFile(fs::path(pyramid_) / "tiles/0/0/0/0.f32s"));
    EXPECT_EQ(c.ReadReply().status, 200);
    EXPECT_EQ(c.ReadReply().body, ReadFile(fs::path(pyramid_) / "tiles/0/1/1/1.f32s"));
  }
  std::vector<std::string> files;
  std::vector<std::string> targets;
  for (int f = 0; f < 6; ++f) {
    for (int y = 0; y < 4; ++y) {
      for (int x = 0; x < 4; ++x) {
        const std::string key = std::to_string(f) + "/2/" + std::to_string(x) + "/" +
                                std::to_string(y);
        targets.push_back("/tiles/" + key + ".f32s");
        files.push_back(ReadFile(fs::path(pyramid_) / ("tiles/" + key + ".f32s")));
      }
    }
  }
  std::atomic<int> good{0}, bad{0};
  std::vector<std::thread> clients;
  for (int t = 0; t < 16; ++t) {
    clients.emplace_back([&, t] {
      Client c(server.port());
      for (int k = 0; k < 24; ++k) {
        const std::size_t i = (t * 7 + k * 5) % targets.size();
        c.Send(Get(targets[i]));
        const Client::Reply r = c.ReadReply();
        (r.status == 200 && r.body == files[i] ? good : bad)++;
      }
    });
  }
  for (auto& c : clients) c.join();
  EXPECT_EQ(good.load(), 16 * 24);
  EXPECT_EQ(bad.load(), 0);
  // Ctrl-C stops it as cleanly as SIGTERM.
  EXPECT_EQ(server.Stop(SIGINT), 0);
  EXPECT_NE(server.output().find("stopped after 387 requests on 17 connections"), std::string::npos)
      << server.output();
}

TEST_F(ServeTest, IdleAndSlowClientsCannotStarveTheWorkers) {
  ServerProcess server({pyramid_, "--port", "0", "--threads", "2", "--timeout", "2"});
  ASSERT_GT(server.port(), 0);
  // Far more idle connections than threads, and clients trickling a request
  // head byte by byte.
  std::vector<std::unique_ptr<Client>> idle;
  for (int i = 0; i < 64; ++i) idle.push_back(std::make_unique<Client>(server.port()));
  std::vector<std::unique_ptr<Client>> slow;
  for (int i = 0; i < 8; ++i) {
    slow.push_back(std::make_unique<Client>(server.port()));
    slow.back()->Send("GET /heal");
  }
  // A normal client is answered at once all the same.
  const auto start = Clock::now();
  EXPECT_EQ(Fetch(server.port(), "/health").status, 200);
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(1));
  // The trickling clients are closed when their deadline (2 s) passes, even
  // though they keep sending.
  const auto t0 = Clock::now();
  bool all_closed = false;
  while (!all_closed && Clock::now() - t0 < std::chrono::seconds(8)) {
    all_closed = true;
    for (auto& c : slow) {
      c->Send("t");
      all_closed = !c->ReadFor(50) && all_closed;
    }
  }
  EXPECT_TRUE(all_closed);
  EXPECT_GE(Clock::now() - t0, std::chrono::milliseconds(1000));
  // So are the idle ones.
  for (auto& c : idle) EXPECT_FALSE(c->ReadFor(3000));
  EXPECT_EQ(Fetch(server.port(), "/health").status, 200);
  EXPECT_EQ(server.Stop(), 0);
  EXPECT_NE(server.output().find("timed out"), std::string::npos);
}

TEST_F(ServeTest, ServesArchivesLikeDirectories) {
  const std::string archive = (dir_ / "etopo.sqlite").string();
  const auto b = testing::RunProgram(
      PLANET_TILE_PATH, {"build", std::string(PLANET_DATA_DIR) + "/etopo5.tif", "-o", archive,
                         "--format", "archive", "--tile-size", "64", "--max-level", "2"});
  ASSERT_EQ(b.status, 0) << b.err;
  ServerProcess dir_server({pyramid_, "--port", "0"});
  ServerProcess archive_server({archive, "--port", "0"});
  ASSERT_GT(archive_server.port(), 0) << archive_server.output();
  EXPECT_NE(archive_server.output().find("(archive elevation"), std::string::npos);
  for (const char* target : {"/tiles/0/0/0/0.f32s", "/tiles/5/2/3/1.f32s", "/sample?lat=10&lon=20"}) {
    Client::Reply a = Fetch(archive_server.port(), target);
    Client::Reply d = Fetch(dir_server.port(), target);
    EXPECT_EQ(a.status, 200) << target;
    EXPECT_EQ(a.body, d.body) << target;
    // Equal bytes: the tags differ only in the generation they name.
    if (a.headers.count("etag")) {
      EXPECT_EQ(a.headers["etag"].substr(10), d.headers["etag"].substr(10)) << target;
      EXPECT_EQ(a.headers["etag"].substr(1, 8), a.headers["x-pyramid-generation"]) << target;
    }
  }
  EXPECT_EQ(Fetch(archive_server.port(), "/tiles/0/3/0/0.f32s").status, 404);
}

TEST_F(ServeTest, SeveralProcessesShareOnePortWithReusePort) {
  ServerProcess first({pyramid_, "--port", "0", "--reuse-port", "--threads", "1"});
  ASSERT_GT(first.port(), 0);
  const std::string port = std::to_string(first.port());
  ServerProcess second({pyramid_, "--port", port, "--reuse-port", "--threads", "1"});
  ASSERT_EQ(second.port(), first.port()) << second.output();
  // The kernel spreads connections over both; each answers the same bytes.
  for (int k = 0; k < 40; ++k) {
    const Client::Reply r = Fetch(first.port(), "/tiles/1/1/0/1.f32s");
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(r.body, ReadFile(fs::path(pyramid_) / "tiles/1/1/0/1.f32s"));
  }
  EXPECT_EQ(first.Stop(), 0);
  EXPECT_EQ(second.Stop(), 0);
  // "stopped after N requests": with 40 connections both got some.
  for (const ServerProcess* p : {&first, &second}) {
    const std::size_t at = p->output().find("stopped after ");
    ASSERT_NE(at, std::string::npos);
    EXPECT_GT(std::atoi(p->output().c_str() + at + 14), 0) << p->output();
  }
}

TEST_F(ServeTest, RefusesMissingOrCorruptPyramidsAndBusyPortsAtStart) {
  auto r = testing::RunProgram(PLANET_TILE_PATH, {"serve", (dir_ / "nope").string()});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err, "planet-tile: error: pyramid '" + (dir_ / "nope").string() +
                       "' does not exist\n");
  EXPECT_TRUE(r.out.empty());
  const fs::path corrupt = dir_ / "corrupt";
  fs::create_directories(corrupt);
  std::ofstream(corrupt / "manifest.json") << "{\"format_version\": 1, \"body\": ";
  r = testing::RunProgram(PLANET_TILE_PATH, {"serve", corrupt.string()});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err.rfind("planet-tile: error: " + (corrupt / "manifest.json").string() +
                            ": not valid JSON",
                        0),
            0u)
      << r.err;
  const fs::path junk = dir_ / "junk.sqlite";
  std::ofstream(junk) << "not a database";
  r = testing::RunProgram(PLANET_TILE_PATH, {"serve", junk.string()});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("is neither a pyramid directory nor a SQLite archive"), std::string::npos);

  ServerProcess first({pyramid_, "--port", "0"});
  ASSERT_GT(first.port(), 0);
  r = testing::RunProgram(PLANET_TILE_PATH,
                          {"serve", pyramid_, "--port", std::to_string(first.port())});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err, "planet-tile: error: cannot listen on 127.0.0.1:" +
                       std::to_string(first.port()) + ": bind: Address already in use\n");
  r = testing::RunProgram(PLANET_TILE_PATH, {"serve", pyramid_, "--port", "70000"});
  EXPECT_EQ(r.status, 2);
}

}  // namespace
}  // namespace planet
