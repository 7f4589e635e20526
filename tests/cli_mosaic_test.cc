// planet-tile build with many inputs, --inputs, add, vertical datums and the
// messages bad input gets, run as a user would.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "cli_test_util.h"
#include "temp_dir.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::RunPlanetTile;

const std::string kEgm = PLANET_DATA_DIR "/egm96_15.tif";

class CliMosaic : public testing::TempDirTest {
 protected:
  // A float32 GeoTIFF of w x h one-degree pixels from (west, north).
  std::string Tiff(const std::string& name, double west, double north, int w, int h,
                   double value) {
    testing::TestTiff t;
    t.width = w;
    t.height = h;
    t.west = west;
    t.north = north;
    t.lon_step = t.lat_step = 1;
    t.rows_per_strip = h;
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) t.values.push_back(value + 10 * j + i);
    }
    const std::string p = Path(name);
    testing::WriteTestTiff(p, t);
    return p;
  }
  // Every file under `root` (or the file itself) with its bytes.
  static std::map<std::string, std::string> Contents(const fs::path& root) {
    std::map<std::string, std::string> files;
    auto read = [](const fs::path& p) {
      std::ifstream in(p, std::ios::binary);
      return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    };
    if (fs::is_regular_file(root)) {
      files[""] = read(root);
      return files;
    }
    for (const auto& e : fs::recursive_directory_iterator(root)) {
      if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = read(e.path());
    }
    return files;
  }
  static std::vector<std::string> Args(std::vector<std::string> a) {
    for (const char* s : {"--tile-size", "64", "--max-level", "3", "-j", "2"}) a.push_back(s);
    return a;
  }
};

TEST_F(CliMosaic, BuildsManyInputsAndAddEqualsBuildingAll) {
  const std::string a = Tiff("a.tif", -40, 40, 40, 40, 100);
  const std::string b = Tiff("b.tif", 0, 40, 40, 40, 500);
  const std::string c = Tiff("c.tif", -10, 10, 20, 20, 2000);
  auto r = RunPlanetTile(Args({"build", a, b, c, "-o", Path("abc")}));
  ASSERT_EQ(r.status, 0) << r.err;
  // All three lie on one 1-degree grid: one raster.
  EXPECT_NE(r.out.find("3 inputs (priority: later), read as 1 source (1 of pieces on one grid)"),
            std::string::npos)
      << r.out;
  r = RunPlanetTile({"verify", Path("abc")});
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  // --inputs: the same list from a file (comments and blank lines skipped).
  {
    std::ofstream list(Path("list.txt"));
    list << "# inputs\n" << a << "\n\n  " << b << "  \n" << c << "\n";
  }
  r = RunPlanetTile(Args({"build", "--inputs", Path("list.txt"), "-o", Path("listed")}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Contents(Path("abc")), Contents(Path("listed")));
  // info lists them in order.
  r = RunPlanetTile({"info", Path("abc")});
  EXPECT_NE(r.out.find("inputs    3, in the order applied:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("    1  " + a + " ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("    3  " + c + " ("), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(RunPlanetTile({"info", Path("abc"), "--json"}).out);
  ASSERT_EQ(j["inputs"].size(), 3u);
  EXPECT_EQ(j["inputs"][1]["path"], b);
  EXPECT_EQ(j["inputs"][1]["order"], 2);
  EXPECT_EQ(j["vertical"]["datum"], "unspecified");
  // build A B then add C: the same bytes as build A B C.
  r = RunPlanetTile(Args({"build", a, b, "-o", Path("added")}));
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunPlanetTile({"add", Path("added"), c, "-j", "2"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("added to " + Path("added") + " (now 3 inputs)"), std::string::npos)
      << r.out;
  EXPECT_EQ(Contents(Path("abc")), Contents(Path("added")));
  EXPECT_FALSE(fs::exists(Path("added") + ".adding"));
  // Adding C again changes nothing.
  r = RunPlanetTile({"add", Path("added"), c});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, c + ": already applied to " + Path("added") + ", skipped\n" + Path("added") +
                       " unchanged\n");
  EXPECT_EQ(Contents(Path("abc")), Contents(Path("added")));
}

// (Archives: mosaic_test's AddTest.)
TEST_F(CliMosaic, PartitionsOfManyInputs) {
  const std::string a = Tiff("a.tif", -40, 40, 40, 40, 100);
  const std::string b = Tiff("b.tif", -10, 10, 20, 20, 2000);
  // Two partitions and the merge: the single build's bytes.
  auto r = RunPlanetTile(Args({"build", a, b, "-o", Path("ab")}));
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* part : {"1/2", "2/2"}) {
    auto args = Args({"build", a, b, "-o", Path("parts"), "--partition", part});
    r = RunPlanetTile(args);
    ASSERT_EQ(r.status, 0) << r.err;
  }
  r = RunPlanetTile({"merge", "-o", Path("parts")});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Contents(Path("ab")), Contents(Path("parts")));
}

TEST_F(CliMosaic, GeoidHeightsConvertedToTheEllipsoid) {
  const std::string h = Tiff("h.tif", 140, 0, 10, 10, 0);  // New Guinea, H = 0 + 10 j + i
  auto r = RunPlanetTile(Args({"build", h, "-o", Path("p"), "--vertical", "geoid",
                               "--output-vertical", "ellipsoid", "--geoid", kEgm}));
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(Path("p") + "/manifest.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["vertical"]["datum"], "ellipsoid");
  EXPECT_EQ(j["vertical"]["geoid"]["path"], kEgm);
  EXPECT_EQ(j["inputs"][0]["vertical"], "geoid");
  // Near (-4.5, 144.5), pixel (4, 4): H = 44; N there is about +60..+80.
  r = RunPlanetTile({"sample", "--pyramid", Path("p"), "--lat", "-4.5", "--lon", "144.5"});
  ASSERT_EQ(r.status, 0) << r.err;
  const double value = std::stod(r.out.substr(r.out.rfind(' ') + 1));
  EXPECT_GT(value, 44 + 50);
  EXPECT_LT(value, 44 + 90);
}

TEST_F(CliMosaic, BadInputsGetOneClearMessage) {
  const std::string a = Tiff("a.tif", -40, 40, 40, 40, 100);
  auto expect = [&](const std::vector<std::string>& args, int status, const std::string& err) {
    const auto r = RunPlanetTile(args);
    EXPECT_EQ(r.status, status) << r.err;
    EXPECT_EQ(r.err, "planet-tile: error: " + err + "\n");
  };
  expect({"build", "--inputs", Path("nope.txt"), "-o", Path("p")}, 2,
         "--inputs: cannot read the list file '" + Path("nope.txt") + "'");
  { std::ofstream(Path("empty.txt")) << "# nothing\n\n"; }
  expect({"build", "--inputs", Path("empty.txt"), "-o", Path("p")}, 2,
         "--inputs: the list file '" + Path("empty.txt") + "' lists no inputs");
  expect({"build", "-o", Path("p")}, 2, "no inputs: give input files or --inputs LIST");
  const std::string imagery = Path("rgb.tif");
  testing::WriteTestTiff(imagery, testing::RgbTestTiff(4, 4, 0, 10, 1));
  std::string mixed = "'";
  mixed += imagery;
  mixed += "' is imagery but '";
  mixed += a;
  mixed += "' is elevation: the inputs of a mosaic must all be of one kind";
  expect({"build", a, imagery, "-o", Path("p")}, 1, mixed);
  expect({"build", a, "-o", Path("p"), "--vertical", "geoid", "--output-vertical", "ellipsoid",
          "--geoid", a},
         1,
         "geoid grid '" + a +
             "' is not global (it covers -40,0,0,40; a geoid grid must span 360 degrees of "
             "longitude and reach both poles)");
  expect({"build", a, "-o", Path("p"), "--vertical", "geoid", "--output-vertical", "ellipsoid"}, 1,
         "converting heights to the ellipsoid datum needs a geoid grid (--geoid GRID.tif)");
  expect({"build", a, "-o", Path("p"), "--priority", "newest"}, 2,
         "--priority must be later or resolution, got 'newest'");
  for (const char* out : {"p", "p.partial"}) EXPECT_FALSE(fs::exists(Path(out))) << out;
  // add: a recorded input that is gone.
  auto r = RunPlanetTile(Args({"build", a, "-o", Path("p")}));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string b = Tiff("b.tif", -10, 10, 20, 20, 2000);
  fs::rename(a, Path("elsewhere.tif"));
  const auto before = Contents(Path("p"));
  expect({"add", Path("p"), b}, 1,
         "input 1 of '" + Path("p") + "', '" + a +
             "', is missing (add reopens every input by its recorded path)");
  EXPECT_EQ(Contents(Path("p")), before);
  EXPECT_FALSE(fs::exists(Path("p") + ".adding"));
  expect({"add", Path("nothere"), b}, 1, "pyramid '" + Path("nothere") + "' does not exist");
}

}  // namespace
}  // namespace planet
