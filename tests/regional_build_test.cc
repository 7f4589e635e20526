// Regional builds across the antimeridian: a raster from 170 E to 170 W
// (written in 0..360 longitudes, west edge 170, east edge 190) builds the
// tiles on both sides of the 180th meridian, with values continuous across
// it, and nothing outside its coverage.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "planet/pyramid.h"
#include "planet/raster.h"
#include "planet/store.h"
#include "temp_dir.h"
#include "test_geotiff.h"

namespace planet {
namespace {

// A smooth field with no jump at the antimeridian (periodic in longitude).
double Field(double lat, double lon) {
  const double l = lon * std::numbers::pi / 180;
  return 1000 + 10 * lat + 20 * std::cos(l) + 5 * std::sin(2 * l);
}

class AntimeridianBuild : public testing::TempDirTest {
 protected:
  // Writes the 170..190 E, 10 S..10 N raster (0.5 degree pixels, pixel is
  // area) and builds it to `output` with 64 px tiles up to level 4.
  std::shared_ptr<const TileStore> Build(StoreFormat format) {
    testing::TestTiff tif;
    tif.width = 40;
    tif.height = 40;
    tif.west = 170;
    tif.north = 10;
    tif.lon_step = tif.lat_step = 0.5;
    for (int j = 0; j < tif.height; ++j) {
      for (int i = 0; i < tif.width; ++i) {
        tif.values.push_back(Field(10 - 0.5 * (j + 0.5), 170 + 0.5 * (i + 0.5)));
      }
    }
    const std::string input = Path("am.tif");
    testing::WriteTestTiff(input, tif);
    auto source = RasterSource::Open(input);
    PyramidBuildOptions o;
    o.output = Path(format == StoreFormat::kArchive ? "am.planet" : "am");
    o.store = format;
    o.layout = {64, 1};
    o.max_level = 4;
    o.threads = 2;
    o.input_path = input;
    const BuildResult r = BuildPyramid(*source, Body(), Mapping(), o);
    EXPECT_FALSE(r.manifest.global);
    return std::shared_ptr<const TileStore>(TileStore::Open(o.output));
  }
};

TEST_F(AntimeridianBuild, BothSidesAreBuiltAndContinuousAndNothingOutside) {
  for (StoreFormat format : {StoreFormat::kDirectory, StoreFormat::kArchive}) {
    SCOPED_TRACE(format == StoreFormat::kArchive ? "archive" : "directory");
    const auto store = Build(format);
    EXPECT_TRUE(VerifyPyramid(*store).empty());
    PyramidSampler sampler(*store);
    // Inside the coverage, on both sides of the antimeridian and right at it
    // (the field's bilinear error at 0.5 degree pixels is below 0.01).
    for (double lat : {-8.0, -3.3, 0.0, 4.1, 8.0}) {
      for (double lon : {171.0, 175.5, 179.9, 180.0, -180.0, -179.9, -175.5, -171.0}) {
        const PyramidSample s = sampler.Sample(lat, lon);
        ASSERT_TRUE(s.present) << lat << ", " << lon;
        ASSERT_TRUE(s.valid) << lat << ", " << lon;
        EXPECT_NEAR(s.values[0], Field(lat, lon), 0.05) << lat << ", " << lon;
      }
    }
    // Values just either side of the meridian agree (no seam there).
    for (double lat : {-5.0, 0.0, 5.0}) {
      const double east = sampler.Sample(lat, 179.999).values.at(0);
      const double west = sampler.Sample(lat, -179.999).values.at(0);
      EXPECT_NEAR(east, west, 0.01) << lat;
    }
    // Outside it: no data, whether the tile is absent or only partly covered.
    for (double lon : {165.0, -165.0, 0.0, 90.0}) {
      const PyramidSample s = sampler.Sample(0, lon);
      EXPECT_FALSE(s.present && s.valid) << lon;
    }
    const PyramidSample north = sampler.Sample(15, 180);
    EXPECT_FALSE(north.present && north.valid);
    // The deepest level holds tiles on both sides, and far fewer than a
    // global level (6 x 4^4 = 1536).
    const auto ids = store->TileIds(4);
    EXPECT_LT(ids.size(), 200u);
    const TileKey east = LocateTile(Body(), Mapping(), 0, 179.5, 4);
    const TileKey west = LocateTile(Body(), Mapping(), 0, -179.5, 4);
    EXPECT_NE(east.id(), west.id());
    EXPECT_TRUE(store->ReadTile(east));
    EXPECT_TRUE(store->ReadTile(west));
  }
}

}  // namespace
}  // namespace planet
