// planet-tile serve without the network: request parsing (targets, numbers,
// Range, If-None-Match, dates) and what TileService answers to every
// endpoint, conditional and range request, and each kind of bad request.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>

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
    service_ = std::make_unique<TileService>(cache_, "global");
  }

  Response Get(const std::string& target) const {
    Request r;
    r.method = "GET";
    r.target = target;
    r.host = "example.org:8080";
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
  const std::vector<std::uint8_t> stored = *global_->ReadBytes(key);
  for (const std::string target : {"/tiles/2/2/1/3", "/tiles/2/2/1/3.f32s"}) {
    const Response r = Get(target);
    ASSERT_EQ(r.status, 200) << r.text;
    EXPECT_EQ(r.body(), std::string_view(reinterpret_cast<const char*>(stored.data()),
                                         stored.size()));
    EXPECT_EQ(Header(r, "ETag"), StrongETag(stored));
    EXPECT_EQ(Header(r, "Content-Type"), "application/octet-stream");
    EXPECT_EQ(Header(r, "Cache-Control"), "public, max-age=3600");
    EXPECT_EQ(Header(r, "Accept-Ranges"), "bytes");
  }
  // With the pyramid's version the tile is immutable.
  const Response v = Get("/tiles/2/2/1/3.f32s?v=" + service_->version());
  EXPECT_EQ(Header(v, "Cache-Control"), "public, max-age=31536000, immutable");
  // HEAD: same headers, no body sent.
  Request head;
  head.method = "HEAD";
  head.target = "/tiles/2/2/1/3";
  const Response h = service_->Handle(head);
  EXPECT_EQ(h.status, 200);
  EXPECT_TRUE(h.head);
  EXPECT_EQ(h.body().size(), stored.size());
}

TEST_F(ServiceTest, ConditionalAndRangeRequests) {
  const std::string etag = Header(Get("/tiles/0/1/0/0"), "ETag");
  Request r;
  r.method = "GET";
  r.target = "/tiles/0/1/0/0";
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
  for (const char* bad : {"/tiles/a/0/0/0", "/tiles/0/1.5/0/0", "/tiles/0/0/0", "/tiles/0/0/0/0/0",
                          "/tiles/0/0/0/x.f32s", "/tiles/0/0/0/0.", "/tiles/+1/0/0/0",
                          "/tiles"}) {
    const Response r = Get(bad);
    EXPECT_EQ(r.status, 400) << bad << " " << r.text;
    EXPECT_EQ(Header(r, "Content-Type"), "application/json");
  }
  EXPECT_EQ(ErrorOf(Get("/tiles/6/0/0/0")), "tile 6/0/0/0: face is outside 0..5");
  EXPECT_EQ(ErrorOf(Get("/tiles/0/3/0/0")), "tile 0/3/0/0: the pyramid has levels 0..2");
  EXPECT_EQ(ErrorOf(Get("/tiles/0/1/2/0")), "tile 0/1/2/0: x and y must be in 0..1 at level 1");
  EXPECT_EQ(ErrorOf(Get("/tiles/-1/0/0/0")), "tile -1/0/0/0: face is outside 0..5");
  EXPECT_EQ(ErrorOf(Get("/tiles/0/0/0/0.png")), "this pyramid stores .f32s tiles, not .png");
  for (const char* missing : {"/tiles/6/0/0/0", "/tiles/0/99/0/0", "/tiles/0/0/0/0.png",
                              "/nothing", "/metadata/x"}) {
    EXPECT_EQ(Get(missing).status, 404) << missing;
  }
  // A regional pyramid: a tile outside its coverage is 404, not 500.
  TileService regional(std::make_shared<TileCache>(regional_, 1 << 20), "regional");
  Request r;
  r.method = "GET";
  r.target = "/tiles/3/3/0/0";
  const Response out = regional.Handle(r);
  EXPECT_EQ(out.status, 404);
  EXPECT_EQ(json::parse(out.text)["error"], "tile 3/3/0/0 is not in the pyramid (outside its coverage)");
  r.target = "/tiles/0/0/0/0";
  EXPECT_EQ(regional.Handle(r).status, 200);
}

TEST_F(ServiceTest, MethodsTraversalAndLengths) {
  Request r;
  r.target = "/tiles/0/0/0/0";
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
  r.target = "/tiles/0/0/0/0";
  const Response method = service_->Handle(r);
  EXPECT_EQ(method.status, 405);
  EXPECT_TRUE(json::accept(method.text)) << method.text;
  r.method = "GET";
  r.target = "/metadata";
  r.host = "\xfe\xff:80";
  const Response meta = service_->Handle(r);
  EXPECT_EQ(meta.status, 200);
  EXPECT_TRUE(json::accept(meta.text));
}

TEST_F(ServiceTest, MetadataIsTheManifestWithATileTemplate) {
  const Response r = Get("/metadata");
  ASSERT_EQ(r.status, 200);
  const json j = json::parse(r.text);
  EXPECT_EQ(j["manifest"], json::parse(global_->manifest().ToJson()));
  EXPECT_EQ(PyramidManifest::FromJson(j["manifest"].dump(), "metadata").max_level, 2);
  EXPECT_EQ(j["tiles"][0], "http://example.org:8080/tiles/{face}/{level}/{x}/{y}.f32s?v=" +
                               service_->version());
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

}  // namespace
}  // namespace planet::server
