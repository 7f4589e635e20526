// Serving and publishing safely, end to end (docs/server.md, "Updates while
// serving" and "Safety"; docs/formats.md, "Publication"): `planet-tile serve`
// under load while `add` and `build --force` publish new generations of its
// pyramid again and again, every body checked against the generation its
// headers name; symbolic links and special files inside a served pyramid;
// buffers of keep-alive connections; RFC 9112 framing on the wire; the
// access log.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "cli_test_util.h"
#include "http_test_client.h"
#include "planet/store.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;
using testing::Client;
using testing::Fetch;
using testing::Get;
using testing::RunPlanetTile;
using testing::ServerProcess;

class PublishTest : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("planet_cli_publish_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A global relief and a regional patch over it.
    testing::TestTiff global;
    global.width = 72;
    global.height = 36;
    global.lon_step = global.lat_step = 5;
    for (int j = 0; j < 36; ++j) {
      for (int i = 0; i < 72; ++i) global.values.push_back(100 * std::sin(i * 0.3) + j * 40);
    }
    testing::WriteTestTiff(Path("global.tif"), global);
    testing::TestTiff patch;
    patch.width = patch.height = 40;
    patch.west = 0;
    patch.north = 40;
    patch.lon_step = patch.lat_step = 1;
    for (int k = 0; k < 1600; ++k) patch.values.push_back(5000 + k);
    testing::WriteTestTiff(Path("patch.tif"), patch);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string Path(const std::string& name) { return (dir_ / name).string(); }
  static std::vector<std::string> Build(const std::vector<std::string>& inputs,
                                        const std::string& out, bool archive) {
    std::vector<std::string> a{"build"};
    a.insert(a.end(), inputs.begin(), inputs.end());
    a.insert(a.end(), {"-o", out, "--tile-size", "64", "--max-level", "2", "-j", "1", "--force"});
    if (archive) a.insert(a.end(), {"--format", "archive"});
    return a;
  }
  static fs::path dir_;
};
fs::path PublishTest::dir_;

// Every tile of a pyramid by key, and its generation.
struct Generation {
  std::string version;
  std::map<std::string, std::string> tiles;  // "F/L/X/Y" -> bytes
};

Generation ReadGeneration(const std::string& path) {
  Generation g;
  const auto store = TileStore::Open(path);
  g.version = store->generation();
  for (int level = 0; level <= store->manifest().max_level; ++level) {
    for (std::uint64_t id : store->TileIds(level)) {
      const TileKey key = TileKey::FromId(id);
      const auto bytes = store->ReadBytes(key);
      g.tiles[key.ToString()] = std::string(bytes->begin(), bytes->end());
    }
  }
  return g;
}

std::string Version(int port) {
  const Client::Reply r = Fetch(port, "/metadata");
  return r.status == 200 ? json::parse(r.body)["version"].get<std::string>() : "";
}

void ServeWhilePublishing(const std::string& a_path, const std::string& b_path,
                          const std::string& live, bool archive,
                          const std::vector<std::string>& a_inputs, const std::string& added) {
  const Generation a = ReadGeneration(a_path), b = ReadGeneration(b_path);
  ASSERT_NE(a.version, b.version);
  ASSERT_EQ(a.tiles.size(), b.tiles.size());
  const std::map<std::string, const Generation*> by_version{{a.version, &a}, {b.version, &b}};
  std::vector<std::string> keys;
  for (const auto& [k, bytes] : a.tiles) keys.push_back(k);

  ASSERT_EQ(RunPlanetTile(PublishTest::Build(a_inputs, live, archive)).status, 0);
  ServerProcess server({live, "--port", "0", "--threads", "2", "--cache-mb", "1"});
  ASSERT_GT(server.port(), 0) << server.output();
  ASSERT_EQ(Version(server.port()), a.version);

  std::atomic<bool> done{false};
  std::atomic<int> good{0}, wrong_bytes{0}, unknown_generation{0}, failed{0};
  std::mutex m;
  std::string first_problem;
  auto problem = [&](const std::string& what) {
    std::lock_guard lock(m);
    if (first_problem.empty()) first_problem = what;
  };
  std::vector<std::thread> clients;
  for (int t = 0; t < 4; ++t) {
    clients.emplace_back([&, t] {
      std::mt19937 rng(t);
      std::unique_ptr<Client> c;
      while (!done) {
        if (!c) c = std::make_unique<Client>(server.port());
        const std::string& key = keys[rng() % keys.size()];
        c->Send(Get("/tiles/" + key + ".f32s"));
        Client::Reply r = c->ReadReply();
        // The server ends a connection after 10000 requests (keep-alive).
        if (r.headers["connection"] == "close") c.reset();
        if (r.status != 200) {
          ++failed;
          problem("status " + std::to_string(r.status) + " for " + key + ": " + r.body);
          c.reset();
          continue;
        }
        const std::string gen = r.headers.count("x-pyramid-generation")
                                    ? r.headers.at("x-pyramid-generation")
                                    : "";
        const auto it = by_version.find(gen);
        if (it == by_version.end()) {
          ++unknown_generation;
          problem("generation '" + gen + "' for " + key);
          continue;
        }
        if (r.body != it->second->tiles.at(key) || r.headers.at("etag").substr(1, 8) != gen) {
          ++wrong_bytes;
          problem("bytes of " + key + " are not generation " + gen + "'s");
          continue;
        }
        ++good;
      }
    });
  }
  // Publish B and A in turn; each must be served within two seconds.
  int publications = 0;
  for (int cycle = 0; cycle < 4; ++cycle) {
    const auto add = RunPlanetTile({"add", live, added, "-j", "1"});
    ASSERT_EQ(add.status, 0) << add.err;
    ++publications;
    auto deadline = Clock::now() + std::chrono::seconds(2);
    while (Version(server.port()) != b.version && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(Version(server.port()), b.version) << "not served within 2 s";
    const auto rebuild = RunPlanetTile(PublishTest::Build(a_inputs, live, archive));
    ASSERT_EQ(rebuild.status, 0) << rebuild.err;
    ++publications;
    deadline = Clock::now() + std::chrono::seconds(2);
    while (Version(server.port()) != a.version && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(Version(server.port()), a.version) << "not served within 2 s";
  }
  done = true;
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(publications, 8);
  EXPECT_GT(good.load(), 100);
  EXPECT_EQ(failed.load(), 0) << first_problem;
  EXPECT_EQ(unknown_generation.load(), 0) << first_problem;
  EXPECT_EQ(wrong_bytes.load(), 0) << first_problem;
  const json health = json::parse(Fetch(server.port(), "/health").body);
  EXPECT_EQ(health["generation_switches"], 8);
  EXPECT_EQ(health["responses"]["5xx"], 0);
  EXPECT_EQ(server.Stop(), 0);
}

TEST_F(PublishTest, ServedDirectoryPyramidsChangeAtomicallyUnderLoad) {
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif")}, Path("a"), false)).status, 0);
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif"), Path("patch.tif")}, Path("b"), false)).status,
            0);
  ServeWhilePublishing(Path("a"), Path("b"), Path("live"), false, {Path("global.tif")},
                       Path("patch.tif"));
  // The retired generations are gone once no reader holds them (the
  // server dropped them; the last ones wait out their grace period).
  std::this_thread::sleep_for(std::chrono::milliseconds(10500));
  EXPECT_GE(RemoveRetiredGenerations(Path("live")), 0);
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find("live.retired-"), std::string::npos) << e.path();
  }
}

TEST_F(PublishTest, ServedArchivesChangeAtomicallyUnderLoad) {
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif")}, Path("a.sqlite"), true)).status, 0);
  ASSERT_EQ(
      RunPlanetTile(Build({Path("global.tif"), Path("patch.tif")}, Path("b.sqlite"), true)).status,
      0);
  ServeWhilePublishing(Path("a.sqlite"), Path("b.sqlite"), Path("live.sqlite"), true,
                       {Path("global.tif")}, Path("patch.tif"));
}

// docs/server.md, "Safety": nothing outside the pyramid is read; a FIFO or a
// huge file cannot hold a worker or the memory.
TEST_F(PublishTest, LinksAndSpecialFilesInAServedPyramidAreNeverFollowed) {
  const std::string p = Path("links");
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif")}, p, false)).status, 0);
  auto tile = [&](const std::string& key) { return fs::path(p) / ("tiles/" + key + ".f32s"); };
  const std::string targets[] = {"0/1/0/0", "0/1/1/0", "0/1/0/1", "0/1/1/1", "1/1/0/0", "1/1/1/0"};
  for (const std::string& k : targets) fs::remove(tile(k));
  fs::create_symlink("/etc/passwd", tile("0/1/0/0"));
  ASSERT_EQ(mkfifo(tile("0/1/1/0").c_str(), 0644), 0);
  fs::create_symlink("/dev/zero", tile("0/1/0/1"));
  std::ofstream(tile("0/1/1/1")).close();
  fs::resize_file(tile("0/1/1/1"), std::uintmax_t{300} << 20);  // sparse, 300 MB
  fs::create_directories(tile("1/1/0/0"));
  fs::create_symlink(Path("no-such-file"), tile("1/1/1/0"));
  // tiles/3 -> a copy of it elsewhere: a linked directory on the way.
  fs::copy(fs::path(p) / "tiles/3", Path("face3-copy"), fs::copy_options::recursive);
  fs::remove_all(fs::path(p) / "tiles/3");
  fs::create_directory_symlink(Path("face3-copy"), fs::path(p) / "tiles/3");

  ServerProcess server({p, "--port", "0", "--threads", "2"});
  ASSERT_GT(server.port(), 0) << server.output();
  std::vector<std::string> all(std::begin(targets), std::end(targets));
  all.push_back("3/1/0/0");
  for (int round = 0; round < 2; ++round) {
    for (const std::string& k : all) {
      const auto start = Clock::now();
      const Client::Reply r = Fetch(server.port(), "/tiles/" + k + ".f32s");
      EXPECT_EQ(r.status, 500) << k << " " << r.body;
      EXPECT_EQ(r.body.find("root:"), std::string::npos) << k;
      EXPECT_NE(json::parse(r.body)["error"].get<std::string>().find("refusing to read"),
                std::string::npos)
          << k << " " << r.body;
      EXPECT_LT(Clock::now() - start, std::chrono::seconds(1)) << k;
    }
  }
  // Two FIFO requests at once do not hold the server.
  Client c1(server.port()), c2(server.port());
  c1.Send(Get("/tiles/0/1/1/0.f32s"));
  c2.Send(Get("/tiles/0/1/1/0.f32s"));
  const Client::Reply h = Fetch(server.port(), "/health");
  EXPECT_EQ(h.status, 503);  // degraded: store reads failed
  EXPECT_EQ(json::parse(h.body)["status"], "degraded");
  EXPECT_EQ(c1.ReadReply().status, 500);
  EXPECT_EQ(c2.ReadReply().status, 500);
  // The other tiles are served as ever.
  EXPECT_EQ(Fetch(server.port(), "/tiles/2/1/0/0.f32s").status, 200);
  EXPECT_EQ(server.Stop(), 0);
}

// docs/server.md, "Memory": a keep-alive connection lets go of a large
// response once it is sent.
TEST_F(PublishTest, KeepAliveConnectionsLetGoOfLargeResponses) {
  const std::string p = Path("buffers");
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif")}, p, false)).status, 0);
  // A long idle timeout: the first connections wait while the others fetch
  // their profiles (slow under the sanitizers).
  ServerProcess server({p, "--port", "0", "--threads", "2", "--timeout", "300"});
  ASSERT_GT(server.port(), 0);
  constexpr int kConnections = 50;
  std::vector<std::unique_ptr<Client>> conns;
  for (int k = 0; k < kConnections; ++k) {
    conns.push_back(std::make_unique<Client>(server.port()));
    conns.back()->Send(Get("/profile?from=-80,-170&to=80,170&n=10000"));
    const Client::Reply r = conns.back()->ReadReply();
    ASSERT_EQ(r.status, 200);
    ASSERT_GT(r.body.size(), std::size_t{1} << 20);  // ~1.8 MB of JSON
    conns.back()->Send(Get("/tiles/0/0/0/0.f32s"));  // and goes on fetching tiles
    ASSERT_EQ(conns.back()->ReadReply().status, 200);
  }
  const json h = json::parse(Fetch(server.port(), "/health").body);
  EXPECT_GE(h["connections"]["open"].get<int>(), kConnections);
  // At most the 8 KiB input buffer each (plus the /health request's own).
  EXPECT_LE(h["connections"]["idle_buffer_bytes"].get<std::uint64_t>(),
            std::uint64_t{kConnections + 1} * 8192)
      << h.dump();
  EXPECT_EQ(server.Stop(), 0);
}

// docs/server.md, "HTTP/1.1 framing": each row on the wire. A request the
// server cannot frame is answered and the connection closed, so that what
// follows it (a smuggled request) is never taken as a request.
TEST_F(PublishTest, RequestFramingFollowsRfc9112OnTheWire) {
  const std::string p = Path("framing");
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif")}, p, false)).status, 0);
  ServerProcess server({p, "--port", "0", "--threads", "2"});
  ASSERT_GT(server.port(), 0);
  const std::string smuggled = "GET /metadata HTTP/1.1\r\nHost: x\r\n\r\n";
  const std::pair<std::string, int> rows[] = {
      {"POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked, identity\r\n\r\n" + smuggled,
       400},
      {"POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: xchunked\r\n\r\n" + smuggled, 400},
      {"POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n\r\n" + smuggled,
       501},
      {"POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked, chunked\r\n\r\n" + smuggled,
       400},
      {"POST /health HTTP/1.0\r\nTransfer-Encoding: chunked\r\nConnection: keep-alive\r\n\r\n0\r\n\r\n" +
           smuggled,
       400},
      {"POST /health HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n" +
           smuggled,
       400},
      {"GET /health HTTP/1.1\r\n\r\n" + smuggled, 400},
      {"GET /health HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n" + smuggled, 400},
      {"GET /health HTTP/1.1\r\nHost: a b\r\n\r\n" + smuggled, 400},
  };
  for (const auto& [request, status] : rows) {
    Client c(server.port());
    c.Send(request);
    Client::Reply r = c.ReadReply();
    EXPECT_EQ(r.status, status) << request;
    EXPECT_EQ(r.headers["connection"], "close") << request;
    EXPECT_TRUE(json::accept(r.body)) << request;
    // Nothing more: the smuggled request is never answered.
    EXPECT_FALSE(c.ReadFor(1000)) << request;
    EXPECT_EQ(c.ReadReply(false, 100).status, 0) << request;
  }
  // A chunked body is read as chunks, and the next request answered.
  Client c(server.port());
  c.Send("POST /health HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n0\r\n\r\n" +
         smuggled);
  EXPECT_EQ(c.ReadReply().status, 405);
  EXPECT_EQ(c.ReadReply().status, 200);
  // HTTP/1.0 without Host is fine.
  Client old(server.port());
  old.Send("GET /health HTTP/1.0\r\n\r\n");
  EXPECT_EQ(old.ReadReply().status, 200);
  EXPECT_EQ(server.Stop(), 0);
}

TEST_F(PublishTest, AccessLogHasALinePerRequestAndMetadataIgnoresHost) {
  const std::string p = Path("logged");
  ASSERT_EQ(RunPlanetTile(Build({Path("global.tif")}, p, false)).status, 0);
  const std::string log = Path("access.log");
  ServerProcess server({p, "--port", "0", "--access-log", log, "--public-url",
                        "https://tiles.example.org/"});
  ASSERT_GT(server.port(), 0) << server.output();
  Client c(server.port());
  c.Send("GET /metadata HTTP/1.1\r\nHost: evil.example\r\nUser-Agent: \"quoted\"\r\n\r\n");
  const Client::Reply meta = c.ReadReply();
  const std::string tmpl = json::parse(meta.body)["tiles"][0];
  EXPECT_EQ(tmpl.rfind("https://tiles.example.org/tiles/{face}/{level}/{x}/{y}.f32s?v=", 0), 0u)
      << tmpl;
  EXPECT_EQ(tmpl.find("evil"), std::string::npos);
  EXPECT_EQ(Fetch(server.port(), "/tiles/0/0/0/0.f32s").status, 200);
  EXPECT_EQ(Fetch(server.port(), "/nowhere").status, 404);
  EXPECT_EQ(server.Stop(), 0);
  std::ifstream in(log);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[0].find("\"GET /metadata HTTP/1.1\" 200 "), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("\"\\\"quoted\\\"\""), std::string::npos) << lines[0];
  EXPECT_EQ(lines[0].rfind("127.0.0.1 - - [", 0), 0u) << lines[0];
  EXPECT_NE(lines[1].find("\"GET /tiles/0/0/0/0.f32s HTTP/1.1\" 200 "), std::string::npos);
  EXPECT_NE(lines[2].find("\" 404 "), std::string::npos);
  const auto store = TileStore::Open(p);
  EXPECT_NE(lines[1].find(" " + store->generation() + " "), std::string::npos) << lines[1];
}

}  // namespace
}  // namespace planet
