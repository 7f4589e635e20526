// planet-tile query, run as a program: exit status, exact error text, JSON.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_test_util.h"
#include "planet/tile.h"

namespace planet {
namespace {

using testing::RunPlanetTile;
using Result = testing::CommandResult;

void ExpectUsageError(const std::vector<std::string>& args, const std::string& message) {
  const Result r = RunPlanetTile(args);
  EXPECT_EQ(r.status, 2) << message;
  EXPECT_EQ(r.err, "planet-tile: error: " + message + "\n");
  EXPECT_EQ(r.out, "");
}

TEST(CliQuery, BadInputIsAUsageError) {
  ExpectUsageError({"query", "--lat", "91", "--lon", "0", "--level", "3"},
                   "--lat 91 is outside [-90, 90] degrees");
  ExpectUsageError({"query", "--lat=-90.5", "--lon", "0", "--level", "3"},
                   "--lat -90.5 is outside [-90, 90] degrees");
  ExpectUsageError({"query", "--lat", "nan", "--lon", "0", "--level", "3"},
                   "--lat 'nan' is not a finite number");
  ExpectUsageError({"query", "--lat", "1", "--lon", "inf", "--level", "3"},
                   "--lon 'inf' is not a finite number");
  ExpectUsageError({"query", "--lat", "1x", "--lon", "0", "--level", "3"},
                   "--lat '1x' is not a finite number");
  ExpectUsageError({"query", "--lat", "1", "--lon", "0", "--level", "31"},
                   "--level 31 is out of range 0..30");
  ExpectUsageError({"query", "--lat", "1", "--lon", "0", "--level=-1"},
                   "--level -1 is out of range 0..30");
  ExpectUsageError({"query", "--lat", "1", "--lon", "0", "--level", "2.5"},
                   "--level '2.5' is not an integer");
  ExpectUsageError({"query", "--tile", "0/1/2"},
                   "--tile: malformed tile key '0/1/2': expected F/L/X/Y (face/level/x/y, "
                   "non-negative integers)");
  ExpectUsageError({"query", "--tile", "6/1/0/0"},
                   "--tile: tile key '6/1/0/0': face 6 is out of range 0..5");
  ExpectUsageError({"query", "--tile", "0/31/0/0"},
                   "--tile: tile key '0/31/0/0': level 31 is out of range 0..30");
  ExpectUsageError({"query", "--tile", "0/1/0/2"},
                   "--tile: tile key '0/1/0/2': y 2 is out of range 0..1 at level 1");
  ExpectUsageError({"query", "--lat", "1", "--lon", "2", "--level", "3", "--tile", "0/0/0/0"},
                   "give either --lat, --lon and --level, or --tile, not both");
  ExpectUsageError({"query"}, "give --lat, --lon and --level, or --tile F/L/X/Y");
  ExpectUsageError({"query", "--lat", "1", "--level", "3"},
                   "missing --lon: a place needs --lat, --lon and --level");
  ExpectUsageError({"query", "--lat", "1", "--lon", "2", "--level", "3", "--body", "pluto"},
                   "--body: invalid body 'pluto': expected wgs84, sphere, moon, mars, "
                   "sphere:R or a,b (radii in metres)");
  ExpectUsageError({"query", "--lat", "1", "--lon", "2", "--level", "3", "--border", "-1"},
                   "--border -1 is out of range 0..65536");
}

// A pyramid brings its own body, mapping and layout: naming others with it
// is a usage error, not a silent override.
TEST(CliQuery, APyramidsMappingCannotBeOverridden) {
  const std::string dir = ::testing::TempDir() + "/query_override_" + std::to_string(getpid());
  ASSERT_EQ(RunPlanetTile({"build", std::string(PLANET_DATA_DIR) + "/etopo5.tif", "-o", dir,
                           "--max-level", "0", "--tile-size", "64", "--force"})
                .status,
            0);
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--method", "gnomonic"}, {"--body", "sphere"},
        {"--tile-size", "128"}, {"--border", "2"}}) {
    std::vector<std::string> args{"query", "--pyramid", dir, "--lat", "1", "--lon", "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    const Result r = RunPlanetTile(args);
    EXPECT_EQ(r.status, 2) << extra[0];
    EXPECT_EQ(r.err.rfind("planet-tile: error: " + extra[0] + " excludes --pyramid", 0), 0u) << r.err;
  }
  const Result ok = RunPlanetTile({"query", "--pyramid", dir, "--lat", "1", "--lon", "2", "--json"});
  ASSERT_EQ(ok.status, 0) << ok.err;
  EXPECT_EQ(nlohmann::json::parse(ok.out)["method"], "qsc");
  std::filesystem::remove_all(dir);
}

TEST(CliQuery, KnownPlaceAsJson) {
  const Result r =
      RunPlanetTile({"query", "--lat", "46.55", "--lon", "7.98", "--level", "12", "--json"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const nlohmann::json j = nlohmann::json::parse(r.out);
  // qsc on WGS84 (the defaults, those of every pyramid): just north of
  // face 0, on face 4.
  EXPECT_EQ(j["key"], "4/12/2357/4025");
  EXPECT_EQ(j["face"], 4);
  EXPECT_EQ(j["level"], 12);
  EXPECT_EQ(j["x"], 2357);
  EXPECT_EQ(j["y"], 4025);
  EXPECT_EQ(j["method"], "qsc");
  EXPECT_EQ(j["body"], "wgs84");
  EXPECT_EQ(j["tile_size"], 256);
  EXPECT_EQ(j["border"], 1);
  const TileKey t(4, 12, 2357, 4025);
  EXPECT_EQ(j["id"].get<std::uint64_t>(), t.id());
  char hex[32];
  std::snprintf(hex, sizeof hex, "0x%016llx", static_cast<unsigned long long>(t.id()));
  EXPECT_EQ(j["id_hex"], hex);
  // The pixel position agrees with the library and lies in the interior.
  const Body body;
  const Mapping mapping;
  const PixelLocation p = LocatePixel(body, mapping, 46.55, 7.98, 12);
  EXPECT_EQ(p.tile, t);
  EXPECT_DOUBLE_EQ(j["pixel"][0].get<double>(), p.px);
  EXPECT_DOUBLE_EQ(j["pixel"][1].get<double>(), p.py);
  EXPECT_GE(p.px, 1);
  EXPECT_LE(p.px, 257);
  // Corners surround the place (a ~2 km tile), in image order.
  ASSERT_EQ(j["corners"].size(), 4u);
  const auto corners = TileCorners(body, mapping, t);
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(j["corners"][i][0].get<double>(), corners[i].lat);
    EXPECT_DOUBLE_EQ(j["corners"][i][1].get<double>(), corners[i].lon);
    EXPECT_NEAR(corners[i].lat, 46.55, 0.03);
    EXPECT_NEAR(corners[i].lon, 7.98, 0.03);
  }
  EXPECT_NEAR(j["center"][0].get<double>(), 46.5534944675, 1e-9);
  EXPECT_NEAR(j["center"][1].get<double>(), 7.9841194371, 1e-9);
  // qsc tiles are equal-area on the sphere; on WGS84 a level-12 tile is
  // within 1% of the mean (510.07e12 m^2 / (6 * 4^12) = 5.067e6 m^2).
  EXPECT_NEAR(j["area_m2"].get<double>(), 5060559.874, 1e-2);
  EXPECT_EQ(j["parent"], "4/11/1178/2012");
  EXPECT_EQ(j["children"].size(), 4u);
  EXPECT_EQ(j["neighbors"]["right"], "4/12/2358/4025");
  EXPECT_EQ(j["neighbors"]["top_left"], "4/12/2356/4024");
}

TEST(CliQuery, TileAsJsonAndText) {
  Result r = RunPlanetTile(
      {"query", "--tile", "0/1/1/0", "--json", "--method", "qsc", "--body", "sphere"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["key"], "0/1/1/0");
  EXPECT_EQ(j["parent"], "0/0/0/0");
  // In Hilbert order: this last quarter of the face's curve ends at the
  // face's top-right tile.
  EXPECT_EQ(j["children"], nlohmann::json::array({"0/2/3/1", "0/2/2/1", "0/2/2/0", "0/2/3/0"}));
  // QSC is equal-area: a level-1 tile is 1/24 of the sphere.
  const double r_earth = 6371008.8;
  EXPECT_NEAR(j["area_m2"].get<double>() / (4 * 3.141592653589793 * r_earth * r_earth / 24), 1,
              1e-10);
  // The top-right corner is the cube corner of faces 0, 2, 4.
  EXPECT_TRUE(j["neighbors"]["top_right"].is_null());
  EXPECT_EQ(j["neighbors"]["right"], "2/1/0/0");
  EXPECT_EQ(j["neighbors"]["top"], "4/1/1/1");
  EXPECT_EQ(j["neighbors"]["top_left"], "4/1/0/1");
  EXPECT_FALSE(j.contains("pixel"));

  r = RunPlanetTile({"query", "--tile", "0/1/1/0"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("key       0/1/1/0\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  top_right     none (cube corner: only 3 tiles meet)\n"),
            std::string::npos)
      << r.out;
  // Longitudes wrap: 7.98 + 360 k is the same place.
  const Result a = RunPlanetTile({"query", "--lat", "46.55", "--lon", "727.98", "--level", "12"});
  EXPECT_EQ(a.status, 0);
  EXPECT_NE(a.out.find("key       4/12/2357/4025\n"), std::string::npos) << a.out;
}

}  // namespace
}  // namespace planet
