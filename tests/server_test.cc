// planet-tile serve without the network: request parsing (targets, numbers,
// Range, If-None-Match, dates) and what TileService answers to every
// endpoint, conditional and range request, and each kind of bad request.
#include <gtest/gtest.h>
#include <unistd.h>

#include <libdeflate.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "http_util.h"
#include "planet/pyramid.h"
#include "planet/raster.h"
#include "test_geotiff.h"
#include "test_pyramid.h"
#include "tile_service.h"

namespace planet::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Service options with a tile cache of `bytes`.
ServiceOptions CacheOf(std::size_t bytes) {
  ServiceOptions o;
  o.cache_bytes = bytes;
  return o;
}

int StatusOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const HttpError& e) {
    return e.status;
  }
  return 0;
}

TEST(HttpUtil, TargetsSplitDecodeAndRefuseTraversal) {
  Target t = ParseTarget("/tiles/0/1/%30/1.png?v=ab&x=1+2&y=%2F");
  EXPECT_EQ(t.segments, (std::vector<std::string>{"tiles", "0", "1", "0", "1.png"}));
  EXPECT_EQ(t.Param("v"), "ab");
  EXPECT_EQ(t.Param("x"), "1 2");
  EXPECT_EQ(t.Param("y"), "/");
  EXPECT_EQ(t.Param("z"), std::nullopt);
  EXPECT_TRUE(ParseTarget("/").segments.empty());
  EXPECT_EQ(ParseTarget("/metadata/").segments, std::vector<std::string>{"metadata"});
  EXPECT_EQ(StatusOf([] { ParseTarget("/a?x=1&x=2").Param("x"); }), 400);
  EXPECT_EQ(StatusOf([] { ParseTarget("/a?x=1").AllowOnly({"y"}); }), 400);
  for (const char* bad : {"/tiles/../manifest.json", "/tiles/%2e%2e/x", "/tiles/./x",
                          "/tiles/0%2F1", "/tiles/0%5c1", "/tiles/0%00", "/tiles//0", "tiles",
                          "", "/a%zz", "/a%4", "/a b", "/a\x01", "/a?x=%g0"}) {
    EXPECT_EQ(StatusOf([&] { ParseTarget(bad); }), 400) << bad;
  }
  std::string long_target(kMaxTargetLength + 1, 'a');
  long_target[0] = '/';
  EXPECT_EQ(StatusOf([&] { ParseTarget(long_target); }), 414);
  std::string many = "/a?";
  for (std::size_t i = 0; i <= kMaxQueryParameters; ++i) {
    many += 'p';
    many += std::to_string(i);
    many += "=1&";
  }
  EXPECT_EQ(StatusOf([&] { ParseTarget(many); }), 400);
}

TEST(HttpUtil, NumbersAreStrict) {
  EXPECT_EQ(ParseNumber("1e3", "x"), 1000);
  EXPECT_EQ(ParseNumber("+2.5", "x"), 2.5);
  EXPECT_EQ(ParseNumber("-0.25", "x"), -0.25);
  for (const char* bad : {"", " 1", "1 ", "nan", "inf", "1e999", "0x10", "1,5", "+", "--1"}) {
    EXPECT_EQ(StatusOf([&] { ParseNumber(bad, "x"); }), 400) << bad;
  }
  EXPECT_EQ(ParseInteger("-3", "i", -5, 5), -3);
  for (const char* bad : {"", "-", "1.0", "12345678901", "6", "1e2", "+1"}) {
    EXPECT_EQ(StatusOf([&] { ParseInteger(bad, "i", -5, 5); }), 400) << bad;
  }
  try {
    ParseInteger("7", "level", 0, 5);
  } catch (const HttpError& e) {
    EXPECT_STREQ(e.what(), "level 7 is outside 0..5");
  }
  EXPECT_EQ(ParseLatLon("46.5,7.9", "p"), (std::pair<double, double>(46.5, 7.9)));
  EXPECT_EQ(StatusOf([] { ParseLatLon("91,0", "from"); }), 400);
  EXPECT_EQ(StatusOf([] { ParseLatLon("0;0", "from"); }), 400);
}

TEST(HttpUtil, RangesFollowRfc9110) {
  auto r = ParseRange("bytes=0-9", 100);
  ASSERT_TRUE(r.range);
  EXPECT_EQ(r.range->first, 0u);
  EXPECT_EQ(r.range->length, 10u);
  r = ParseRange("bytes=90-", 100);
  EXPECT_EQ(r.range->first, 90u);
  EXPECT_EQ(r.range->length, 10u);
  r = ParseRange("bytes=-30", 100);
  EXPECT_EQ(r.range->first, 70u);
  EXPECT_EQ(r.range->length, 30u);
  r = ParseRange("bytes=-300", 100);  // more than there is: all of it
  EXPECT_EQ(r.range->first, 0u);
  EXPECT_EQ(r.range->length, 100u);
  r = ParseRange("bytes=50-1000", 100);
  EXPECT_EQ(r.range->length, 50u);
  EXPECT_TRUE(ParseRange("bytes=100-", 100).unsatisfiable);
  EXPECT_TRUE(ParseRange("bytes=-0", 100).unsatisfiable);
  for (const char* ignored : {"", "items=0-1", "bytes=0-1,5-6", "bytes=5-1", "bytes=a-b",
                              "bytes=99999999999999999999-"}) {
    r = ParseRange(ignored, 100);
    EXPECT_FALSE(r.range) << ignored;
    EXPECT_FALSE(r.unsatisfiable) << ignored;
  }
}

TEST(HttpUtil, IfNoneMatchAndDates) {
  EXPECT_TRUE(IfNoneMatchMatches("\"a-1\"", "\"a-1\""));
  EXPECT_TRUE(IfNoneMatchMatches("W/\"a-1\"", "\"a-1\""));
  EXPECT_TRUE(IfNoneMatchMatches("\"x\", \"a-1\"", "\"a-1\""));
  EXPECT_TRUE(IfNoneMatchMatches("*", "\"a-1\""));
  EXPECT_FALSE(IfNoneMatchMatches("\"a-2\"", "\"a-1\""));
  EXPECT_FALSE(IfNoneMatchMatches("a-1", "\"a-1\""));
  EXPECT_EQ(HttpDate(784111777), "Sun, 06 Nov 1994 08:49:37 GMT");
}

TEST(HttpUtil, TileCoordinatesHaveOneSpelling) {
  EXPECT_EQ(ParseCanonicalIndex("0", "x"), 0);
  EXPECT_EQ(ParseCanonicalIndex("4095", "x"), 4095);
  for (const char* bad : {"", "-0", "+1", "01", "00", "1e0", " 1", "1 ", "0x1", "12345678901"}) {
    EXPECT_EQ(StatusOf([&] { ParseCanonicalIndex(bad, "x"); }), 400) << bad;
  }
  // A % escape or a trailing slash marks a target as not canonical.
  EXPECT_TRUE(ParseTarget("/tiles/%30/0/0/0.f32s").escaped);
  EXPECT_FALSE(ParseTarget("/tiles/0/0/0/0.f32s").escaped);
  EXPECT_TRUE(ParseTarget("/tiles/0/0/0/0.f32s/").trailing_slash);
  EXPECT_FALSE(ParseTarget("/tiles/0/0/0/0.f32s").trailing_slash);
}

// docs/server.md, "HTTP/1.1 framing": each row of the table.
TEST(HttpUtil, FramingFollowsRfc9112) {
  auto status = [](unsigned version, std::vector<std::string_view> te,
                   std::vector<std::string_view> cl, std::vector<std::string_view> host) {
    RequestFraming f;
    f.version = version;
    f.transfer_encoding = std::move(te);
    f.content_length = std::move(cl);
    f.host = std::move(host);
    return StatusOf([&] { CheckFraming(f); });
  };
  EXPECT_EQ(status(11, {}, {}, {"x"}), 0);
  EXPECT_EQ(status(11, {"chunked"}, {}, {"x"}), 0);
  EXPECT_EQ(status(11, {"Chunked"}, {}, {"x"}), 0);
  EXPECT_EQ(status(11, {}, {"12"}, {"example.org:8080"}), 0);
  EXPECT_EQ(status(11, {}, {"12", "12"}, {"[::1]:80"}), 0);
  EXPECT_EQ(status(10, {}, {}, {}), 0);  // HTTP/1.0 may omit Host
  EXPECT_EQ(status(11, {"chunked, identity"}, {}, {"x"}), 400);
  EXPECT_EQ(status(11, {"xchunked"}, {}, {"x"}), 400);
  EXPECT_EQ(status(11, {"chunked", "identity"}, {}, {"x"}), 400);  // two field lines
  EXPECT_EQ(status(11, {"gzip, chunked"}, {}, {"x"}), 501);
  EXPECT_EQ(status(11, {"chunked, chunked"}, {}, {"x"}), 400);
  EXPECT_EQ(status(11, {""}, {}, {"x"}), 400);
  EXPECT_EQ(status(10, {"chunked"}, {}, {}), 400);
  EXPECT_EQ(status(11, {"chunked"}, {"5"}, {"x"}), 400);
  EXPECT_EQ(status(11, {}, {"1", "2"}, {"x"}), 400);
  EXPECT_EQ(status(11, {}, {"-1"}, {"x"}), 400);
  EXPECT_EQ(status(11, {}, {"1, 2"}, {"x"}), 400);
  EXPECT_EQ(status(11, {}, {}, {}), 400);
  EXPECT_EQ(status(11, {}, {}, {"a", "b"}), 400);
  EXPECT_EQ(status(10, {}, {}, {"a", "a"}), 400);
  for (std::string_view bad : {"", "a b", "a/b", "[::1", "x:port", "x:123456", ":80", "a\x01"}) {
    EXPECT_EQ(status(11, {}, {}, {bad}), 400) << bad;
  }
}

TEST(HttpUtil, AcceptEncodingGzip) {
  EXPECT_TRUE(AcceptsGzip("gzip"));
  EXPECT_TRUE(AcceptsGzip("deflate, gzip;q=0.5, br"));
  EXPECT_TRUE(AcceptsGzip("*"));
  EXPECT_TRUE(AcceptsGzip("x-gzip"));
  EXPECT_FALSE(AcceptsGzip(""));
  EXPECT_FALSE(AcceptsGzip("br, deflate"));
  EXPECT_FALSE(AcceptsGzip("gzip;q=0"));
  EXPECT_FALSE(AcceptsGzip("*, gzip;q=0.0"));
  EXPECT_FALSE(AcceptsGzip("identity"));
}

// A global pyramid of ETOPO5 and a regional one of a synthetic raster.
class ServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = testing::SuiteDir("server");
    global_ = testing::BuildEtopoPyramid((dir_ / "global").string());

    testing::TestTiff tif;
    tif.width = 40;
    tif.height = 40;
    tif.west = 0;
    tif.north = 20;
    tif.lon_step = tif.lat_step = 0.5;
    for (int k = 0; k < 1600; ++k) tif.values.push_back(k);
    const std::string in = (dir_ / "regional.tif").string();
    testing::WriteTestTiff(in, tif);
    auto rsrc = RasterSource::Open(in);
    PyramidBuildOptions o;
    o.output = (dir_ / "regional").string();
    o.layout = {64, 1};
    o.max_level = 3;
    BuildPyramid(*rsrc, Body(), Mapping(), o);
    regional_ = std::shared_ptr<const TileStore>(TileStore::Open(o.output));
  }
  static void TearDownTestSuite() {
    global_.reset();
    regional_.reset();
    fs::remove_all(dir_);
  }
  void SetUp() override {
    cache_ = std::make_shared<TileCache>(global_, 16 << 20);
    service_ = std::make_unique<TileService>(global_, "global", CacheOf(16 << 20));
  }

  Response Get(const std::string& target) const {
    Request r;
    r.method = "GET";
    r.target = target;
    return service_->Handle(r);
  }
  static std::string Header(const Response& r, const std::string& name) {
    for (const auto& [k, v] : r.headers) {
      if (k == name) return v;
    }
    return "";
  }
  static std::string ErrorOf(const Response& r) { return json::parse(r.text)["error"]; }

  static fs::path dir_;
  static std::shared_ptr<const TileStore> global_, regional_;
  std::shared_ptr<TileCache> cache_;
  std::unique_ptr<TileService> service_;
};
fs::path ServiceTest::dir_;
std::shared_ptr<const TileStore> ServiceTest::global_, ServiceTest::regional_;

TEST_F(ServiceTest, TilesAreTheStoredBytesWithStrongETags) {
  const TileKey key(2, 2, 1, 3);
  const StoredBytes stored = *global_->Read(key);
  const Response r = Get("/tiles/2/2/1/3.f32s");
  ASSERT_EQ(r.status, 200) << r.text;
  EXPECT_EQ(r.body(), std::string_view(reinterpret_cast<const char*>(stored.bytes.data()),
                                       stored.bytes.size()));
  // The tag names the generation: "<generation>-<length hex>-<CRC-32 hex>".
  EXPECT_EQ(Header(r, "ETag"),
            StrongETag(global_->generation(), stored.bytes.size(), stored.crc32));
  EXPECT_EQ(Header(r, "X-Pyramid-Generation"), global_->generation());
  EXPECT_EQ(r.generation, global_->generation());
  EXPECT_EQ(Header(r, "Content-Type"), "application/octet-stream");
  EXPECT_EQ(Header(r, "Cache-Control"), "no-cache");
  EXPECT_EQ(Header(r, "Accept-Ranges"), "bytes");
  // With the pyramid's version the tile is immutable.
  const Response v = Get("/tiles/2/2/1/3.f32s?v=" + service_->version());
  EXPECT_EQ(Header(v, "Cache-Control"), "public, max-age=31536000, immutable");
  // HEAD: same headers, no body sent.
  Request head;
  head.method = "HEAD";
  head.target = "/tiles/2/2/1/3.f32s";
  const Response h = service_->Handle(head);
  EXPECT_EQ(h.status, 200);
  EXPECT_TRUE(h.head);
  EXPECT_EQ(h.body().size(), stored.bytes.size());
}

TEST_F(ServiceTest, ConditionalAndRangeRequests) {
  const std::string etag = Header(Get("/tiles/0/1/0/0.f32s"), "ETag");
  Request r;
  r.method = "GET";
  r.target = "/tiles/0/1/0/0.f32s";
  r.if_none_match = etag;
  Response got = service_->Handle(r);
  EXPECT_EQ(got.status, 304);
  EXPECT_TRUE(got.body().empty());
  EXPECT_EQ(Header(got, "ETag"), etag);
  r.if_none_match = "\"0-00000000\"";
  EXPECT_EQ(service_->Handle(r).status, 200);

  r.if_none_match = "";
  r.range = "bytes=10-19";
  got = service_->Handle(r);
  ASSERT_EQ(got.status, 206);
  const std::vector<std::uint8_t> stored = *global_->ReadBytes(TileKey(0, 1, 0, 0));
  EXPECT_EQ(got.body(), std::string_view(reinterpret_cast<const char*>(stored.data()) + 10, 10));
  EXPECT_EQ(Header(got, "Content-Range"), "bytes 10-19/" + std::to_string(stored.size()));
  r.if_range = "\"other\"";  // the client's copy changed: the whole tile
  EXPECT_EQ(service_->Handle(r).status, 200);
  r.if_range = etag;
  EXPECT_EQ(service_->Handle(r).status, 206);
  const std::string past_end = "bytes=" + std::to_string(stored.size()) + "-";
  r.range = past_end;
  got = service_->Handle(r);
  EXPECT_EQ(got.status, 416);
  EXPECT_EQ(Header(got, "Content-Range"), "bytes */" + std::to_string(stored.size()));
}

TEST_F(ServiceTest, BadTileKeysAre400AndTilesOutsideThePyramid404) {
  for (const char* bad : {"/tiles/a/0/0/0.f32s", "/tiles/0/1.5/0/0.f32s", "/tiles/0/0/0",
                          "/tiles/0/0/0/0/0", "/tiles/0/0/0/x.f32s", "/tiles/0/0/0/0.",
                          "/tiles/+1/0/0/0.f32s", "/tiles", "/tiles/-1/0/0/0.f32s"}) {
    const Response r = Get(bad);
    EXPECT_EQ(r.status, 400) << bad << " " << r.text;
    EXPECT_EQ(Header(r, "Content-Type"), "application/json");
  }
  EXPECT_EQ(ErrorOf(Get("/tiles/6/0/0/0.f32s")), "tile 6/0/0/0: face is outside 0..5");
  EXPECT_EQ(ErrorOf(Get("/tiles/0/3/0/0.f32s")), "tile 0/3/0/0: the pyramid has levels 0..2");
  EXPECT_EQ(ErrorOf(Get("/tiles/0/1/2/0.f32s")),
            "tile 0/1/2/0: x and y must be in 0..1 at level 1");
  EXPECT_EQ(ErrorOf(Get("/tiles/0/0/0/0.png")), "this pyramid stores .f32s tiles, not .png");
  for (const char* missing : {"/tiles/6/0/0/0.f32s", "/tiles/0/99/0/0.f32s", "/tiles/0/0/0/0.png",
                              "/nothing", "/metadata/x"}) {
    EXPECT_EQ(Get(missing).status, 404) << missing;
  }
  // A regional pyramid: a tile outside its coverage is 404, not 500.
  TileService regional(regional_, "regional", CacheOf(1 << 20));
  Request r;
  r.method = "GET";
  r.target = "/tiles/3/3/0/0.f32s";
  const Response out = regional.Handle(r);
  EXPECT_EQ(out.status, 404);
  EXPECT_EQ(json::parse(out.text)["error"], "tile 3/3/0/0 is not in the pyramid (outside its coverage)");
  r.target = "/tiles/0/0/0/0.f32s";
  EXPECT_EQ(regional.Handle(r).status, 200);
}

TEST_F(ServiceTest, MethodsTraversalAndLengths) {
  Request r;
  r.target = "/tiles/0/0/0/0.f32s";
  for (const char* m : {"POST", "PUT", "DELETE", "PATCH", "TRACE", "get"}) {
    r.method = m;
    const Response got = service_->Handle(r);
    EXPECT_EQ(got.status, 405) << m;
    EXPECT_EQ(Header(got, "Allow"), "GET, HEAD, OPTIONS");
  }
  r.method = "OPTIONS";  // a CORS preflight
  const Response pre = service_->Handle(r);
  EXPECT_EQ(pre.status, 204);
  EXPECT_EQ(Header(pre, "Access-Control-Allow-Methods"), "GET, HEAD, OPTIONS");
  EXPECT_NE(Header(pre, "Access-Control-Allow-Headers").find("Range"), std::string::npos);
  for (const char* bad : {"/tiles/../manifest.json", "/../../etc/passwd", "/%2e%2e/manifest.json",
                          "/tiles/0%2f0/0/0", "/metadata/..", "//etc/passwd"}) {
    EXPECT_EQ(Get(bad).status, 400) << bad;
  }
  EXPECT_EQ(Get("/manifest.json").status, 404);
  std::string long_target(5000, 'a');
  long_target[0] = '/';
  EXPECT_EQ(Get(long_target).status, 414);
}

// Regression (fuzz_tile_service): an error message echoing request text that
// is not UTF-8 made the JSON writer throw out of Handle, and `GET /%ff`
// killed the server (std::terminate). Invalid bytes become U+FFFD.
TEST_F(ServiceTest, RequestTextThatIsNotUtf8GetsItsErrorNotACrash) {
  const Response endpoint = Get("/%ff");
  EXPECT_EQ(endpoint.status, 404);
  EXPECT_EQ(ErrorOf(endpoint), "no such endpoint '/\xef\xbf\xbd' (see /)");
  Request r;
  r.method = "OPTION\x91\x91S";
  r.target = "/tiles/0/0/0/0.f32s";
  const Response method = service_->Handle(r);
  EXPECT_EQ(method.status, 405);
  EXPECT_TRUE(json::accept(method.text)) << method.text;
  r.method = "GET";
  r.target = "/tiles/\xfe/0/0/0.f32s";
  const Response tile = service_->Handle(r);
  EXPECT_EQ(tile.status, 400);
  EXPECT_TRUE(json::accept(tile.text));
}

TEST_F(ServiceTest, MetadataIsTheManifestWithATileTemplate) {
  const Response r = Get("/metadata");
  ASSERT_EQ(r.status, 200);
  const json j = json::parse(r.text);
  EXPECT_EQ(j["manifest"], json::parse(global_->manifest().ToJson()));
  EXPECT_EQ(PyramidManifest::FromJson(j["manifest"].dump(), "metadata").max_level, 2);
  // Root-relative without --public-url: never built from the request.
  EXPECT_EQ(j["tiles"][0], "/tiles/{face}/{level}/{x}/{y}.f32s?v=" + service_->version());
  EXPECT_EQ(service_->version(), global_->generation());
  EXPECT_EQ(j["minzoom"], 0);
  EXPECT_EQ(j["maxzoom"], 2);
  EXPECT_EQ(j["bounds"], json::array({-180, -90, 180, 90}));
  const json h = json::parse(Get("/health").text);
  EXPECT_EQ(h["status"], "ok");
  EXPECT_GE(h["requests"].get<int>(), 2);
  EXPECT_EQ(Get("/").status, 200);
}

TEST_F(ServiceTest, SamplesAndProfilesMatchTheLibrary) {
  json j = json::parse(Get("/sample?lat=46.55&lon=7.98").text);
  const PyramidSample s = cache_->Sample(46.55, 7.98);
  EXPECT_EQ(j["value"].get<double>(), s.values[0]);
  EXPECT_EQ(j["tile"], s.location.tile.ToString());
  EXPECT_EQ(j["level"], 2);
  j = json::parse(Get("/sample?lat=0&lon=0&level=1").text);
  EXPECT_EQ(j["value"].get<double>(), cache_->Sample(0, 0, 1).values[0]);
  j = json::parse(Get("/sample?points=0,0;10,20;-89.9,179.9").text);
  ASSERT_EQ(j["samples"].size(), 3u);
  EXPECT_EQ(j["samples"][1]["value"].get<double>(), cache_->Sample(10, 20).values[0]);

  j = json::parse(Get("/profile?from=-10,170&to=60,-120&n=5").text);
  const auto p = cache_->Profile({-10, 170}, {60, -120}, 5);
  ASSERT_EQ(j["points"].size(), 5u);
  EXPECT_EQ(j["distance_m"].get<double>(), p.back().distance_m);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(j["points"][k]["value"].get<double>(), p[k].sample.values[0]);
    EXPECT_EQ(j["points"][k]["distance_m"].get<double>(), p[k].distance_m);
  }
  EXPECT_EQ(json::parse(Get("/profile?from=0,0&to=1,1").text)["points"].size(), 100u);

  const std::pair<const char*, const char*> bad[] = {
      {"/sample?lat=abc&lon=0", "place latitude 'abc' is not a finite number"},
      {"/sample?lat=91&lon=0", "place latitude '91' is outside [-90, 90]"},
      {"/sample?lat=0&lon=0&level=3", "level 3 is outside 0..2"},
      {"/sample?lat=0", "sample needs lat and lon (or points)"},
      {"/sample?lat=0&lon=0&foo=1", "unknown parameter 'foo'"},
      {"/sample?lat=0&lat=1&lon=0", "parameter 'lat' is given twice"},
      {"/sample?points=0,0;x", "point 'x' is not 'lat,lon'"},
      {"/profile?from=0,0", "profile needs from=lat,lon and to=lat,lon"},
      {"/profile?from=0,0&to=1,1&n=1", "n 1 is outside 2..10000"},
      {"/profile?from=0,0&to=1,nan", "to longitude 'nan' is not a finite number"},
  };
  for (const auto& [target, message] : bad) {
    const Response r = Get(target);
    EXPECT_EQ(r.status, 400) << target;
    EXPECT_EQ(ErrorOf(r), message) << target;
  }
}


// The ETOPO5 pyramid built at `out` (64 px tiles, levels 0..max_level),
// replacing what is there (a new generation, published atomically).
void BuildGeneration(const fs::path& out, int max_level) {
  auto source = RasterSource::Open(std::string(PLANET_DATA_DIR) + "/etopo5.tif");
  PyramidBuildOptions o;
  o.output = out.string();
  o.layout = {64, 1};
  o.max_level = max_level;
  o.force = true;
  BuildPyramid(*source, Body(), Mapping(), o);
}

std::string BodyOf(const Response& r) { return std::string(r.body()); }

std::string HeaderOf(const Response& r, const std::string& name) {
  for (const auto& [k, v] : r.headers) {
    if (k == name) return v;
  }
  return "";
}

Response GetFrom(const TileService& s, const std::string& target) {
  Request r;
  r.method = "GET";
  r.target = target;
  return s.Handle(r);
}

TEST(Generations, TheServiceSwitchesTogetherAndOldVersionsKeepTheirBytes) {
  const fs::path dir = testing::SuiteDir("server_generations");
  const fs::path p = dir / "pyr";
  BuildGeneration(p, 1);
  TileService service(TileStore::Open(p.string()), "pyr", CacheOf(4 << 20));
  const std::string v1 = service.version();
  const Response t1 = GetFrom(service, "/tiles/0/1/0/0.f32s");
  ASSERT_EQ(t1.status, 200);
  EXPECT_EQ(HeaderOf(t1, "X-Pyramid-Generation"), v1);
  EXPECT_EQ(HeaderOf(t1, "ETag").substr(1, 9), v1 + "-");
  EXPECT_FALSE(service.Refresh());  // nothing new yet

  BuildGeneration(p, 2);  // levels 0..2: other tiles' bytes, another manifest
  // Until it refreshes, the service answers from the generation it has.
  EXPECT_EQ(GetFrom(service, "/tiles/0/2/0/0.f32s").status, 404);
  ASSERT_TRUE(service.Refresh());
  const std::string v2 = service.version();
  EXPECT_NE(v2, v1);
  const Response t2 = GetFrom(service, "/tiles/0/1/0/0.f32s");
  EXPECT_EQ(HeaderOf(t2, "X-Pyramid-Generation"), v2);
  EXPECT_EQ(HeaderOf(t2, "ETag").substr(1, 9), v2 + "-");
  EXPECT_EQ(GetFrom(service, "/tiles/0/2/0/0.f32s").status, 200);
  const auto json2 = json::parse(GetFrom(service, "/metadata").text);
  EXPECT_EQ(json2["version"], v2);
  EXPECT_EQ(json2["maxzoom"], 2);
  // The old version still gets its own bytes, immutable, while kept.
  const Response old = GetFrom(service, "/tiles/0/1/0/0.f32s?v=" + v1);
  ASSERT_EQ(old.status, 200);
  EXPECT_EQ(BodyOf(old), BodyOf(t1));
  EXPECT_EQ(HeaderOf(old, "X-Pyramid-Generation"), v1);
  EXPECT_EQ(HeaderOf(old, "ETag"), HeaderOf(t1, "ETag"));
  EXPECT_EQ(HeaderOf(old, "Cache-Control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(GetFrom(service, "/tiles/0/1/0/0.f32s?v=" + v2).status, 200);
  // A version never served, or one no longer kept: 404 naming the current.
  const Response gone = GetFrom(service, "/tiles/0/1/0/0.f32s?v=0badbeef");
  EXPECT_EQ(gone.status, 404);
  EXPECT_EQ(json::parse(gone.text)["current_version"], v2);
  EXPECT_EQ(json::parse(gone.text)["error"],
            "version 0badbeef of this pyramid is no longer served; the current version is " + v2 +
                " (see /metadata)");
  EXPECT_EQ(GetFrom(service, "/tiles/0/1/0/0.f32s?v=xyz").status, 400);
  const auto health = json::parse(GetFrom(service, "/health").text);
  EXPECT_EQ(health["generation"], v2);
  EXPECT_EQ(health["generations_kept"], json::array({v1}));
  EXPECT_EQ(health["generation_switches"], 1);
  fs::remove_all(dir);
}

TEST(Generations, OldGenerationsAreDroppedAfterTheirTime) {
  const fs::path dir = testing::SuiteDir("server_generations_keep");
  const fs::path p = dir / "pyr";
  BuildGeneration(p, 0);
  ServiceOptions o = CacheOf(1 << 20);
  o.keep_generation_s = 0;
  TileService service(TileStore::Open(p.string()), "pyr", o);
  const std::string v1 = service.version();
  BuildGeneration(p, 1);
  ASSERT_TRUE(service.Refresh());  // switches and drops the old one (kept 0 s)
  EXPECT_EQ(GetFrom(service, "/tiles/0/0/0/0.f32s?v=" + v1).status, 404);
  EXPECT_TRUE(json::parse(GetFrom(service, "/health").text)["generations_kept"].empty());
  fs::remove_all(dir);
}

TEST(Faults, AStoreFaultIsNeverCachedAsAnAnswer) {
  const fs::path dir = testing::SuiteDir("server_faults");
  const fs::path p = dir / "pyr";
  BuildGeneration(p, 1);
  TileService service(TileStore::Open(p.string()), "pyr", CacheOf(4 << 20));
  const fs::path tile = p / "tiles/2/1/1/0.f32s";
  const fs::path aside = dir / "aside.f32s";
  fs::rename(tile, aside);
  // Missing but listed in the index: 503, not 404, and retried next time.
  for (int k = 0; k < 2; ++k) {
    const Response r = GetFrom(service, "/tiles/2/1/1/0.f32s");
    EXPECT_EQ(r.status, 503);
    EXPECT_EQ(HeaderOf(r, "Retry-After"), "1");
    EXPECT_NE(json::parse(r.text)["error"].get<std::string>().find("is in its index but its file"),
              std::string::npos);
  }
  Response h = GetFrom(service, "/health");
  EXPECT_EQ(h.status, 503);
  json hj = json::parse(h.text);
  EXPECT_EQ(hj["status"], "degraded");
  EXPECT_EQ(hj["store_errors"]["last_5s"], 2);
  EXPECT_EQ(hj["store_errors"]["total"], 2);
  // A multi-point sample answers the other points and marks the bad one.
  const LatLon bad_place = TileCenter(planet::Body(), Mapping(), TileKey(2, 1, 1, 0));
  const json samples = json::parse(GetFrom(service, "/sample?points=0,0;" +
                                                        std::to_string(bad_place.lat) + "," +
                                                        std::to_string(bad_place.lon) + "&level=1")
                                       .text)["samples"];
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_TRUE(samples[0]["valid"].get<bool>());
  EXPECT_EQ(samples[1]["status"], 503);
  EXPECT_TRUE(samples[1].contains("error"));
  // Back in place: served, and /health recovers by itself.
  fs::rename(aside, tile);
  EXPECT_EQ(GetFrom(service, "/tiles/2/1/1/0.f32s").status, 200);
  // Corrupt: 500 (never a 200 with other bytes), not cached either.
  const std::string good = [&] {
    std::ifstream in(tile, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }();
  {
    std::fstream f(tile, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(64);
    f.put(static_cast<char>(good[64] ^ 0x55));
  }
  TileService fresh(TileStore::Open(p.string()), "pyr", CacheOf(4 << 20));
  EXPECT_EQ(GetFrom(fresh, "/tiles/2/1/1/0.f32s").status, 500);
  std::ofstream(tile, std::ios::binary) << good;
  EXPECT_EQ(GetFrom(fresh, "/tiles/2/1/1/0.f32s").status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(kHealthWindowSeconds * 1000 + 200));
  h = GetFrom(service, "/health");
  EXPECT_EQ(h.status, 200);
  EXPECT_EQ(json::parse(h.text)["status"], "ok");
  fs::remove_all(dir);
}

TEST(Gzip, JsonBodiesAreGzippedForClientsThatAcceptIt) {
  const fs::path dir = testing::SuiteDir("server_gzip");
  const fs::path p = dir / "pyr";
  BuildGeneration(p, 0);
  TileService service(TileStore::Open(p.string()), "pyr", CacheOf(1 << 20));
  Request r;
  r.method = "GET";
  r.target = "/profile?from=0,0&to=10,10&n=500";
  const Response plain = service.Handle(r);
  r.accept_encoding = "gzip, deflate";
  const Response zipped = service.Handle(r);
  EXPECT_EQ(HeaderOf(zipped, "Content-Encoding"), "gzip");
  EXPECT_EQ(HeaderOf(zipped, "Vary"), "Accept-Encoding");
  EXPECT_EQ(HeaderOf(plain, "Content-Encoding"), "");
  EXPECT_LT(zipped.text.size(), plain.text.size() / 3);
  std::vector<char> out(plain.text.size() + 16);
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  std::size_t n = 0;
  ASSERT_EQ(libdeflate_gzip_decompress(d, zipped.text.data(), zipped.text.size(), out.data(),
                                       out.size(), &n),
            LIBDEFLATE_SUCCESS);
  libdeflate_free_decompressor(d);
  EXPECT_EQ(std::string(out.data(), n), plain.text);
  // Tiles are sent as stored.
  r.target = "/tiles/0/0/0/0.f32s";
  EXPECT_EQ(HeaderOf(service.Handle(r), "Content-Encoding"), "");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace planet::server
