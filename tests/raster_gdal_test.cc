// Rasters read through GDAL's module (gdal_module.h, raster_gdal.cc): a
// gdalbuildvrt of four ETOPO5 pieces builds the file's pyramid byte for
// byte; NetCDF and SRTM .hgt files are read with their georeferencing;
// damaged and unusable files get one clear message naming them. The test
// files are made with gdal-bin (gdal_translate, gdalbuildvrt, gdalwarp).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "cli_test_util.h"
#include "planet/pyramid.h"
#include "planet/raster.h"
#include "planet/store.h"
#include "temp_dir.h"
#include "test_pyramid.h"

namespace planet {
namespace {

using testing::TempDirTest;

const std::string kEtopo = std::string(PLANET_DATA_DIR) + "/etopo5.tif";

class RasterGdalTest : public TempDirTest {
 protected:
  // Runs a gdal-bin tool; fails the test when it fails.
  void Gdal(const std::string& tool, std::vector<std::string> args) {
    args.insert(args.begin(), "-q");
    const testing::CommandResult r = testing::RunProgram("/usr/bin/" + tool, args);
    ASSERT_EQ(r.status, 0) << tool << ": " << r.err;
  }
  // ETOPO5 cut at its middle column and row with gdal_translate -srcwin,
  // and their gdalbuildvrt.
  std::string Pieces() {
    const std::vector<std::vector<std::string>> windows = {
        {"0", "0", "2160", "1080"}, {"2160", "0", "2160", "1080"},
        {"0", "1080", "2160", "1081"}, {"2160", "1080", "2160", "1081"}};
    std::vector<std::string> vrt_args = {Path("tiles.vrt")};
    for (std::size_t k = 0; k < windows.size(); ++k) {
      const std::string piece = Path("p" + std::to_string(k) + ".tif");
      std::vector<std::string> args = {"-srcwin"};
      args.insert(args.end(), windows[k].begin(), windows[k].end());
      args.insert(args.end(), {kEtopo, piece});
      Gdal("gdal_translate", args);
      vrt_args.push_back(piece);
    }
    Gdal("gdalbuildvrt", vrt_args);
    return Path("tiles.vrt");
  }
  static std::map<std::uint64_t, std::vector<std::uint8_t>> Tiles(const std::string& pyramid) {
    return testing::TileBytes(pyramid);
  }
  static std::string OpenError(const std::string& path) {
    try {
      RasterSource::Open(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "opened";
  }
};

TEST_F(RasterGdalTest, VrtOfPiecesBuildsTheFilesPyramid) {
  const std::string vrt = Pieces();
  const auto file = RasterSource::Open(kEtopo);
  const auto v = RasterSource::Open(vrt);
  EXPECT_EQ(v->spec().format, "gdal/VRT");
  EXPECT_EQ(v->spec().width, 4320);
  EXPECT_EQ(v->spec().height, 2161);
  EXPECT_EQ(v->spec().type, SampleType::kInt16);
  EXPECT_EQ(v->spec().geo.west, file->spec().geo.west);
  EXPECT_EQ(v->spec().geo.north, file->spec().geo.north);
  EXPECT_EQ(v->spec().geo.crs, "EPSG:4326");
  for (const auto& [x, y] : {std::pair{0, 0}, {2159, 1079}, {2160, 1080}, {4319, 2160}, {777, 1500}}) {
    EXPECT_EQ(v->PixelValues(x, y), file->PixelValues(x, y)) << x << " " << y;
  }
  PyramidBuildOptions o;
  o.layout = {64, 1};
  o.max_level = 3;
  o.threads = 2;
  o.output = Path("file");
  BuildPyramid(*file, Body(), Mapping(), o);
  o.output = Path("vrt");
  BuildPyramid(*v, Body(), Mapping(), o);
  const auto a = Tiles(Path("file")), b = Tiles(Path("vrt"));
  ASSERT_EQ(a.size(), 510u);
  EXPECT_TRUE(a == b);
}

// NetCDF (GEBCO's format) and SRTM .hgt (PixelIsPoint 1-degree tiles).
TEST_F(RasterGdalTest, NetCdfAndHgtAreReadWithTheirGeoreferencing) {
  Gdal("gdal_translate", {"-of", "netCDF", kEtopo, Path("e.nc")});
  const auto file = RasterSource::Open(kEtopo);
  const auto nc = RasterSource::Open(Path("e.nc"));
  EXPECT_EQ(nc->spec().format, "gdal/netCDF");
  EXPECT_NEAR(nc->spec().geo.west, file->spec().geo.west, 1e-9);
  EXPECT_NEAR(nc->spec().geo.north, file->spec().geo.north, 1e-9);
  EXPECT_NEAR(nc->spec().geo.lon_step, file->spec().geo.lon_step, 1e-12);
  for (const auto& [x, y] : {std::pair{0, 0}, {2160, 1080}, {4319, 2160}, {3000, 400}}) {
    EXPECT_EQ(nc->PixelValues(x, y), file->PixelValues(x, y)) << x << " " << y;
  }
  // A 1-degree tile at 3 arc-seconds: 1201 x 1201 pixel centres from 46 N 7 E.
  const double h = 0.5 / 1200;
  Gdal("gdal_translate", {"-of", "SRTMHGT", "-projwin", std::to_string(7 - h), std::to_string(47 + h),
                          std::to_string(8 + h), std::to_string(46 - h), "-outsize", "1201", "1201",
                          kEtopo, Path("N46E007.hgt")});
  const auto hgt = RasterSource::Open(Path("N46E007.hgt"));
  EXPECT_EQ(hgt->spec().format, "gdal/SRTMHGT");
  EXPECT_EQ(hgt->spec().width, 1201);
  EXPECT_EQ(hgt->spec().type, SampleType::kInt16);
  EXPECT_NEAR(hgt->spec().geo.west, 7 - h, 1e-9);
  EXPECT_NEAR(hgt->spec().geo.north, 47 + h, 1e-9);
  EXPECT_NEAR(hgt->spec().geo.lon_step, 1.0 / 1200, 1e-12);
  ASSERT_TRUE(hgt->spec().nodata.has_value());
  EXPECT_EQ(*hgt->spec().nodata, -32768);
}

TEST_F(RasterGdalTest, DamagedAndUnusableFilesAreOneClearError) {
  const std::string vrt = Pieces();
  std::ifstream in(vrt);
  const std::string xml((std::istreambuf_iterator<char>(in)), {});
  // Cut short.
  std::ofstream(Path("cut.vrt")) << xml.substr(0, xml.size() / 2);
  EXPECT_EQ(OpenError(Path("cut.vrt")).rfind("'" + Path("cut.vrt") + "': corrupt or truncated VRT file (", 0),
            0u)
      << OpenError(Path("cut.vrt"));
  // A source that is not there.
  const std::size_t at = xml.find("p3.tif");
  ASSERT_NE(at, std::string::npos);
  const std::string missing = xml.substr(0, at) + "gone.tif" + xml.substr(at + 6);
  std::ofstream(Path("missing.vrt")) << missing;
  EXPECT_EQ(OpenError(Path("missing.vrt")),
            "'" + Path("missing.vrt") + "' names '" + Path("gone.tif") + "', which is missing or unreadable");
  // A projected CRS (UTM 32N), through GDAL as through libtiff.
  Gdal("gdalwarp", {"-t_srs", "EPSG:32632", "-te", "300000", "5000000", "400000", "5100000", "-tr",
                    "1000", "1000", kEtopo, Path("utm.tif")});
  Gdal("gdal_translate", {"-of", "VRT", Path("utm.tif"), Path("utm.vrt")});
  EXPECT_EQ(OpenError(Path("utm.vrt")),
            "'" + Path("utm.vrt") +
                "': projected CRS EPSG:32632 (WGS 84 / UTM zone 32N) is not supported: libplanet reads "
                "latitude/longitude (geographic) rasters; reproject it to EPSG:4326 first (e.g. "
                "gdalwarp -t_srs EPSG:4326)");
  // The CLI: one message, exit status 1, nothing written.
  const testing::CommandResult r =
      testing::RunProgram(PLANET_TILE_PATH, {"build", Path("missing.vrt"), "-o", Path("out")});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err, "planet-tile: error: '" + Path("missing.vrt") + "' names '" + Path("gone.tif") +
                       "', which is missing or unreadable\n");
  EXPECT_FALSE(std::filesystem::exists(Path("out")));
}

}  // namespace
}  // namespace planet
