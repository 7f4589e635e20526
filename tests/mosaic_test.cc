// Many inputs: vertical datums (EGM96), mosaics (priority, nodata, seams,
// the tile index, open-file bound), builds over mosaics (one input equals
// the single build, partitions) and adding inputs to a finished pyramid.
#include "planet/mosaic.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "planet/pyramid.h"
#include "planet/vertical.h"
#include "temp_dir.h"
#include "test_pyramid.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::TempDirTest;

const std::string kEgm96 = std::string(PLANET_DATA_DIR) + "/egm96_15.tif";

// ---------------------------------------------------------------------------
// Vertical datums.

TEST(Vertical, ShiftsGoFromGeoidToEllipsoidByAddingN) {
  EXPECT_EQ(VerticalShiftSign(VerticalDatum::kGeoid, VerticalDatum::kEllipsoid), 1);
  EXPECT_EQ(VerticalShiftSign(VerticalDatum::kEllipsoid, VerticalDatum::kGeoid), -1);
  EXPECT_EQ(VerticalShiftSign(VerticalDatum::kGeoid, VerticalDatum::kGeoid), 0);
  EXPECT_EQ(VerticalShiftSign(VerticalDatum::kUnspecified, VerticalDatum::kEllipsoid), 0);
  EXPECT_EQ(ParseVerticalDatum("geoid"), VerticalDatum::kGeoid);
  EXPECT_EQ(ParseVerticalDatum("ellipsoid"), VerticalDatum::kEllipsoid);
  EXPECT_FALSE(ParseVerticalDatum("msl"));
}

TEST(Vertical, Egm96MatchesNgaPublishedUndulations) {
  const auto geoid = GeoidGrid::Open(kEgm96);
  // NGA's EGM96 readme (WW15MGH.GRD, OUTINTPT.DAT): latitude, longitude
  // (0..360), N in metres, interpolated from the same 15' grid with NGA's
  // own (spline) interpolation, which bilinear follows within 0.06 m here.
  struct Point {
    double lat, lon, n;
  };
  const Point nga[] = {
      {38.6281550, 269.7791550, -31.628}, {-14.6212170, 305.0211140, -2.969},
      {46.8743190, 102.4487290, -43.575}, {-23.6174460, 133.8747120, 15.871},
      {38.6254730, 359.9995000, 50.066},  {-0.4667440, 0.0023000, 17.329},
  };
  for (const Point& p : nga) {
    EXPECT_NEAR(geoid->Undulation(p.lat, p.lon), p.n, 0.1) << p.lat << " " << p.lon;
    EXPECT_NEAR(geoid->Undulation(p.lat, p.lon - 360), p.n, 0.1) << p.lat << " " << p.lon;
  }
}

TEST(Vertical, Egm96ExtremesLieNearNewGuineaAndSouthOfIndia) {
  const auto geoid = GeoidGrid::Open(kEgm96);
  double hi = -1e9, lo = 1e9;
  LatLon at_hi{}, at_lo{};
  for (double lat = -89.5; lat <= 89.5; lat += 0.25) {
    for (double lon = -180; lon < 180; lon += 0.25) {
      const double n = geoid->Undulation(lat, lon);
      if (n > hi) {
        hi = n;
        at_hi = {lat, lon};
      }
      if (n < lo) {
        lo = n;
        at_lo = {lat, lon};
      }
    }
  }
  EXPECT_NEAR(hi, 85.4, 0.5);  // the New Guinea high
  EXPECT_GT(at_hi.lat, -10);
  EXPECT_LT(at_hi.lat, 0);
  EXPECT_GT(at_hi.lon, 140);
  EXPECT_LT(at_hi.lon, 150);
  EXPECT_NEAR(lo, -106.5, 1.0);  // the Indian Ocean low
  EXPECT_GT(at_lo.lat, 0);
  EXPECT_LT(at_lo.lat, 10);
  EXPECT_GT(at_lo.lon, 75);
  EXPECT_LT(at_lo.lon, 85);
}

class MosaicTest : public TempDirTest {
 protected:
  // A float32 raster of w x h pixels from (west, north) at `step` degrees
  // whose pixel (i, j) holds f(lat, lon) of its centre (NaN: the nodata
  // value -9999).
  std::string Write(const std::string& name, double west, double north, int w, int h,
                    double step, const std::function<double(double, double)>& f) {
    testing::TestTiff t;
    t.width = w;
    t.height = h;
    t.west = west;
    t.north = north;
    t.lon_step = t.lat_step = step;
    t.nodata = "-9999";
    t.rows_per_strip = h;
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const double v = f(north - (j + 0.5) * step, west + (i + 0.5) * step);
        t.values.push_back(std::isnan(v) ? -9999 : v);
      }
    }
    const std::string path = Path(name);
    testing::WriteTestTiff(path, t);
    return path;
  }
  static double Plane(double lat, double lon) { return 100 * lat + 10 * lon; }
  // An 8-bit RGB raster like Write's: channel c of pixel (i, j) holds
  // f(lat, lon) + 40 c, clamped to 0..255.
  std::string WriteRgb(const std::string& name, double west, double north, int w, int h,
                       double step, const std::function<double(double, double)>& f) {
    testing::TestTiff t = testing::RgbTestTiff(w, h, west, north, step);
    t.rows_per_strip = h;
    t.values.clear();
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const double v = f(north - (j + 0.5) * step, west + (i + 0.5) * step);
        for (int c = 0; c < 3; ++c) t.values.push_back(std::clamp(std::round(v + 40 * c), 0.0, 255.0));
      }
    }
    const std::string path = Path(name);
    testing::WriteTestTiff(path, t);
    return path;
  }

  PyramidBuildOptions Options(const std::string& out) const {
    PyramidBuildOptions o;
    o.output = Path(out);
    o.layout = {64, 1};
    o.threads = 2;
    return o;
  }
  static std::map<std::uint64_t, std::vector<std::uint8_t>> Tiles(const std::string& pyramid) {
    return testing::TileBytes(pyramid);
  }
};

TEST_F(MosaicTest, GeoidGridMustBeGlobal) {
  const std::string regional = Write("regional.tif", 0, 10, 10, 10, 1, Plane);
  try {
    GeoidGrid::Open(regional);
    FAIL() << "a regional geoid grid was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "geoid grid '" + regional +
                  "' is not global (it covers 0,0,10,10; a geoid grid must span 360 degrees of "
                  "longitude and reach both poles)");
  }
  EXPECT_THROW(GeoidGrid::Open(Path("missing.tif")), InputError);
}

TEST_F(MosaicTest, LaterInputsWinAndNodataShowsTheOneBeneath) {
  const std::string base = Write("base.tif", 0, 10, 20, 10, 1, [](double, double) { return 1; });
  // A patch with a hole (nodata) over lon 4..6.
  const std::string patch = Write("patch.tif", 2, 8, 6, 6, 1, [](double, double lon) {
    return lon > 4 && lon < 6 ? NAN : 2.0;
  });
  const Body body;
  const Mapping mapping;
  const FaceGrid grid{0, 0.5, 0.35, 0.004, 64, 64};  // about lon 0..27, lat -12..16 on face 0
  auto value_at = [&](const RasterMosaic& m, double lat, double lon) {
    const std::vector<std::size_t> all = m.by_priority();
    std::vector<float> out(64 * 64);
    ResampleMosaic(m, all, body, mapping, grid, ResampleOptions{}, out.data());
    // The grid pixel nearest to (lat, lon).
    const FaceUV<double> uv = LatLonToFaceUV(body, mapping, lat, lon);
    const int i = static_cast<int>((UToS(uv.u) - grid.s0) / grid.step);
    const int j = static_cast<int>((VToT(uv.v) - grid.t0) / grid.step);
    EXPECT_TRUE(i >= 0 && i < 64 && j >= 0 && j < 64) << lat << " " << lon;
    return out[static_cast<std::size_t>(j) * 64 + i];
  };
  MosaicOptions later;
  const auto m = RasterMosaic::Open({{base}, {patch}}, later);
  EXPECT_EQ(m->by_priority(), (std::vector<std::size_t>{1, 0}));
  EXPECT_EQ(value_at(*m, 5, 3), 2.0f);    // the patch wins
  EXPECT_EQ(value_at(*m, 5, 5), 1.0f);    // its hole shows the base
  EXPECT_EQ(value_at(*m, 5, 12), 1.0f);   // outside the patch
  const auto reversed = RasterMosaic::Open({{patch}, {base}}, later);
  EXPECT_EQ(value_at(*reversed, 5, 3), 1.0f);  // the base, later, wins
  MosaicOptions finest;
  finest.priority = MosaicPriority::kResolution;
  const std::string fine = Write("fine.tif", 2, 8, 12, 12, 0.5, [](double, double) { return 3; });
  const auto by_res = RasterMosaic::Open({{fine}, {base}}, finest);
  EXPECT_EQ(by_res->by_priority(), (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(value_at(*by_res, 5, 3), 3.0f);  // the finer input wins although it comes first
}

TEST_F(MosaicTest, InputsMustBeOfOneKind) {
  const std::string elevation = Write("e.tif", 0, 10, 4, 4, 1, Plane);
  const std::string imagery = Path("rgb.tif");
  testing::WriteTestTiff(imagery, testing::RgbTestTiff(4, 4, 0, 10, 1));
  try {
    RasterMosaic::Open({{elevation}, {imagery}});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "'" + imagery + "' is imagery but '" + elevation +
                                         "' is elevation: the inputs of a mosaic must all be of "
                                         "one kind");
  }
  MosaicOptions to_ellipsoid;
  to_ellipsoid.output_vertical = VerticalDatum::kEllipsoid;
  try {
    RasterMosaic::Open({{elevation, VerticalDatum::kGeoid}}, to_ellipsoid);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "converting heights to the ellipsoid datum needs a geoid grid (MosaicOptions::geoid_path)");
  }
}

class SeamTest : public MosaicTest,
                 public ::testing::WithParamInterface<std::tuple<double, double, bool>> {};

// Two inputs on one grid that abut along a meridian give the single
// raster's values exactly (they are one source: taps read across the
// seam): near the equator, and on the north face where the seam is its
// diagonal. Two inputs on different grids (the east one's origin a third
// of a pixel off) leave no gap and differ from the single raster only
// within the one-sided interpolation next to the seam (steps between
// output pixels on the north face cross the east input's west edge, where
// its x coordinate wraps by 360 degrees: a footprint must not span the wrap).
TEST_P(SeamTest, AbuttingInputsLeaveNoGapAtTheSeam) {
  const auto [west_lon, north, shifted] = GetParam();
  const std::string whole = Write("whole.tif", west_lon, north, 200, 100, 0.1, Plane);
  const std::string west = Write("west.tif", west_lon, north, 100, 100, 0.1, Plane);
  const double east_west = west_lon + 10 + (shifted ? 0.1 / 3 : 0.0);
  const std::string east = Write("east.tif", east_west, north, 100, 100, 0.1, Plane);
  PyramidBuildOptions o = Options("single");
  o.max_level = 4;
  const auto single = RasterMosaic::Open({{whole}});
  BuildPyramid(*single, Body(), Mapping(), o);
  o.output = Path("mosaic");
  const auto mosaic = RasterMosaic::Open({{west}, {east}});
  EXPECT_EQ(mosaic->source_count(), shifted ? 2u : 1u);
  BuildPyramid(*mosaic, Body(), Mapping(), o);
  const auto a = TileStore::Open(Path("single")), b = TileStore::Open(Path("mosaic"));
  EXPECT_TRUE(VerifyPyramid(*b).empty());
  ASSERT_EQ(a->TileIds(4), b->TileIds(4));
  std::size_t valid = 0, identical = 0;
  for (const std::uint64_t id : a->TileIds(4)) {
    const TileKey key = TileKey::FromId(id);
    const TileImage ta = *a->ReadTile(key), tb = *b->ReadTile(key);
    for (std::size_t k = 0; k < ta.values.size(); ++k) {
      if (!shifted) {
        ASSERT_EQ(std::isnan(ta.values[k]), std::isnan(tb.values[k])) << key.ToString();
      }
      if (std::isnan(ta.values[k]) && std::isnan(tb.values[k])) continue;
      if (std::isnan(ta.values[k]) || std::isnan(tb.values[k])) {
        // The shifted east input ends a third of a pixel east of the whole.
        EXPECT_TRUE(shifted) << key.ToString();
        continue;
      }
      ++valid;
      identical += ta.values[k] == tb.values[k];
      // The plane's gradient (10 per degree of longitude) over about one
      // input pixel, or a footprint of a few near the pole.
      EXPECT_NEAR(ta.values[k], tb.values[k], 2.0) << key.ToString();
    }
  }
  EXPECT_GT(valid, 4000u);
  if (shifted) {
    EXPECT_GT(identical, 0u);  // the west input's pixels away from the seam
  } else {
    EXPECT_EQ(identical, valid);
  }
}

INSTANTIATE_TEST_SUITE_P(Meridians, SeamTest,
                         ::testing::Values(std::tuple{0.0, 10.0, false}, std::tuple{-145.0, 80.0, false},
                                           std::tuple{0.0, 10.0, true}, std::tuple{-145.0, 80.0, true}));

// The two BuildPyramid entry points are one build: one source is a mosaic
// of one input, manifest (inputs and vertical datum included) and tiles
// alike, so that `add` takes a single-source build too.
TEST_F(MosaicTest, BothEntryPointsGiveTheSamePyramid) {
  const std::string input = Write("in.tif", -30, 40, 60, 40, 1, Plane);
  const std::string more = Write("more.tif", 20, 30, 20, 20, 1, Plane);
  PyramidBuildOptions o = Options("single");
  o.vertical = VerticalDatum::kEllipsoid;
  const auto src = RasterSource::Open(input);
  const BuildResult single = BuildPyramid(*src, Body(), Mapping(), o);
  EXPECT_FALSE(single.already_complete);
  o.output = Path("mosaic");
  MosaicOptions mo;
  mo.output_vertical = VerticalDatum::kEllipsoid;
  const auto m = RasterMosaic::Open({{input, VerticalDatum::kEllipsoid}}, mo);
  const BuildResult r = BuildPyramid(*m, Body(), Mapping(), o);
  EXPECT_EQ(Tiles(Path("single")), Tiles(Path("mosaic")));
  const PyramidManifest a = TileStore::Open(Path("single"))->manifest();
  const PyramidManifest b = TileStore::Open(Path("mosaic"))->manifest();
  EXPECT_EQ(a.ToJson(), b.ToJson());
  ASSERT_EQ(a.inputs.size(), 1u);
  EXPECT_EQ(a.inputs[0].path, input);
  EXPECT_EQ(a.inputs[0].order, 1);
  EXPECT_EQ(a.inputs[0].vertical, "ellipsoid");
  EXPECT_EQ(a.vertical, "ellipsoid");
  EXPECT_EQ(a.inputs[0].crc32, a.input_crc32);

  // `add` to the single-source build gives the mosaic of both.
  PyramidAddOptions ao;
  ao.pyramid = Path("single");
  ao.inputs = {{more, VerticalDatum::kEllipsoid}};
  ao.threads = 2;
  EXPECT_TRUE(AddToPyramid(ao).changed);
  o.output = Path("both");
  const auto both = RasterMosaic::Open(
      {{input, VerticalDatum::kEllipsoid}, {more, VerticalDatum::kEllipsoid}}, mo);
  BuildPyramid(*both, Body(), Mapping(), o);
  EXPECT_EQ(Tiles(Path("single")), Tiles(Path("both")));
  EXPECT_EQ(TileStore::Open(Path("single"))->manifest().ToJson(),
            TileStore::Open(Path("both"))->manifest().ToJson());
}

// `add` reads the build back from the manifest's record; a record it cannot
// read is named, not guessed at.
TEST_F(MosaicTest, AddRefusesAnUnreadableBuildRecord) {
  const std::string input = Write("in.tif", -30, 40, 60, 40, 1, Plane);
  const std::string more = Write("more.tif", 20, 30, 20, 20, 1, Plane);
  const auto src = RasterSource::Open(input);
  BuildPyramid(*src, Body(), Mapping(), Options("p"));
  const std::string manifest = Path("p") + "/manifest.json";
  std::string text;
  {
    std::ifstream in(manifest);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string later = "\"priority\": \"later\"";
  ASSERT_NE(text.find(later), std::string::npos);
  text.replace(text.find(later), later.size(), "\"priority\": \"loudest\"");
  std::ofstream(manifest) << text;
  PyramidAddOptions ao;
  ao.pyramid = Path("p");
  ao.inputs = {{more}};
  try {
    AddToPyramid(ao);
    FAIL() << "add took a record with an unknown priority";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "the build record of '" + Path("p") +
                                         "' (manifest \"build\") is not readable: unknown "
                                         "priority 'loudest'");
  }
}

// A mosaic of an open source reads through it and never opens the file.
TEST_F(MosaicTest, AMosaicOfAnOpenSourceNeverReopensIt) {
  const std::string input = Write("in.tif", -30, 40, 60, 40, 1, Plane);
  std::shared_ptr<const RasterSource> src = RasterSource::Open(input);
  const auto m = RasterMosaic::Of(src, {input}, {});
  EXPECT_EQ(m->Acquire(0).get(), src.get());
  BuildPyramid(*m, Body(), Mapping(), Options("of"));
  EXPECT_EQ(m->opens(), 0u);
  EXPECT_GT(src->cache_stats().block_reads, 0u);
  EXPECT_EQ(Tiles(Path("of")).size(), TileStore::Open(Path("of"))->manifest().total_tiles());
  // As Open does, a datum for imagery is refused.
  const std::string rgb = Path("rgb.tif");
  testing::WriteTestTiff(rgb, testing::RgbTestTiff(16, 16, -30, 40, 1));
  EXPECT_THROW(RasterMosaic::Of(RasterSource::Open(rgb), {rgb, VerticalDatum::kGeoid}, {}),
               InputError);
}

TEST_F(MosaicTest, TilesReadOnlyTheInputsThatMeetThem) {
  std::vector<MosaicInput> inputs;
  for (int k = 0; k < 6; ++k) {  // six 10 x 10 degree inputs in a row, on two grids by turns
    const double step = k % 2 ? 0.5 : 1;
    inputs.push_back({Write("in" + std::to_string(k) + ".tif", -30 + 10 * k, 40,
                            static_cast<int>(10 / step), static_cast<int>(10 / step), step, Plane)});
  }
  MosaicOptions mo;
  mo.max_open = 2;
  mo.raster.cache_bytes = std::size_t(8) << 20;
  const auto m = RasterMosaic::Open(inputs, mo);
  ASSERT_EQ(m->source_count(), 6u);  // no two neighbours in priority share a grid
  const MosaicTileIndex index(*m, Body(), Mapping(), 3);
  // A tile that only the first input meets reads only the first input.
  const TileKey first = index.TilesOf(0)[3].front();
  std::vector<std::size_t> meeting = index.InputsOf(first);
  ASSERT_FALSE(meeting.empty());
  const double step = 1.0 / (64.0 * first.tiles_per_side());
  const FaceGrid grid{first.face(), first.x() * 64 * step, first.y() * 64 * step, step, 64, 64};
  std::vector<float> out(64 * 64);
  ResampleMosaic(*m, meeting, Body(), Mapping(), grid, ResampleOptions{}, out.data());
  for (std::size_t i = 0; i < m->size(); ++i) {
    const bool meets = std::find(meeting.begin(), meeting.end(), i) != meeting.end();
    if (!meets) {
      EXPECT_EQ(m->cache_stats(i).block_reads, 0u) << i;
    }
  }
  std::size_t reads = 0;
  for (std::size_t i : meeting) reads += m->cache_stats(i).block_reads;
  EXPECT_GT(reads, 0u);
  // A tile far away meets none: no data, nothing read.
  EXPECT_TRUE(index.InputsOf(TileKey(5, 3, 0, 0)).empty());
  // Every input in turn: never more than max_open open at once.
  for (std::size_t i = 0; i < m->size(); ++i) m->Acquire(i);
  for (std::size_t i = 0; i < m->size(); ++i) m->Acquire(i);
  EXPECT_LE(m->peak_open(), 2u);
  EXPECT_GE(m->opens(), 12u);
  // The build: the union of the inputs' tiles, verified.
  PyramidBuildOptions o = Options("p");
  o.max_level = 3;
  BuildPyramid(*m, Body(), Mapping(), o);
  const auto store = TileStore::Open(o.output);
  EXPECT_TRUE(VerifyPyramid(*store).empty());
  EXPECT_EQ(store->TileIds(3).size(), index.AllTiles()[3].size());
  EXPECT_LE(m->peak_open(), 2u);
}

TEST_F(MosaicTest, GeoidHeightsBecomeEllipsoidalHeights) {
  // Orthometric height 0 everywhere (the geoid itself) and 100 m.
  const std::string zero =
      Write("zero.tif", -180, 90, 360, 180, 1, [](double, double) { return 0.0; });
  MosaicOptions mo;
  mo.output_vertical = VerticalDatum::kEllipsoid;
  mo.geoid_path = kEgm96;
  const auto m = RasterMosaic::Open({{zero, VerticalDatum::kGeoid}}, mo);
  PyramidBuildOptions o = Options("h");
  o.max_level = 3;
  const BuildResult r = BuildPyramid(*m, Body(), Mapping(), o);
  EXPECT_EQ(r.manifest.vertical, "ellipsoid");
  EXPECT_EQ(r.manifest.geoid_path, kEgm96);
  EXPECT_EQ(r.manifest.inputs[0].vertical, "geoid");
  const auto store = TileStore::Open(o.output);
  const auto geoid = GeoidGrid::Open(kEgm96);
  // h = H + N: the pyramid holds N (bilinear twice: within a few decimetres).
  for (const LatLon p : {LatLon{-4.5, 147.25}, LatLon{4.75, 78.75}, LatLon{46.87, 102.45},
                         LatLon{38.63, -90.22}}) {
    const PyramidSample s = SamplePyramid(*store, p.lat, p.lon);
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.values[0], geoid->Undulation(p.lat, p.lon), 1.0) << p.lat << " " << p.lon;
  }
  EXPECT_GT(SamplePyramid(*store, -4.5, 147.25).values[0], 75);
  EXPECT_LT(SamplePyramid(*store, 4.75, 78.75).values[0], -95);
}

// ---------------------------------------------------------------------------
// Partitions and add.

TEST_F(MosaicTest, PartitionedMosaicMergesToTheSingleBuild) {
  const std::string a = Write("a.tif", -20, 30, 30, 30, 1, Plane);
  const std::string b = Write("b.tif", 0, 20, 40, 30, 0.5, Plane);
  const auto m = RasterMosaic::Open({{a}, {b}});
  PyramidBuildOptions o = Options("single");
  BuildPyramid(*m, Body(), Mapping(), o);
  o.output = Path("parts");
  for (int i = 1; i <= 3; ++i) {
    o.partition = PyramidPartition{i, 3, std::nullopt};
    BuildPyramid(*m, Body(), Mapping(), o);
  }
  PyramidMergeOptions mo;
  mo.output = Path("parts");
  MergePyramidPartitions(mo);
  EXPECT_EQ(Tiles(Path("single")), Tiles(Path("parts")));
  EXPECT_EQ(TileStore::Open(Path("single"))->manifest().ToJson(),
            TileStore::Open(Path("parts"))->manifest().ToJson());
}

class AddTest : public MosaicTest, public ::testing::WithParamInterface<int> {};

// Build A B equals build A then add B, byte for byte; tiles B does not touch
// keep their bytes; adding B again changes nothing.
TEST_P(AddTest, BuildOfBothEqualsAddingTheSecond) {
  const int variant = GetParam();  // 0 directory float32, 1 archive, 2 int16, 3 RGB imagery
  const bool rgb = variant == 3;
  const auto pattern = [](double lat, double lon) { return 120 + 2 * lat + std::sin(lon); };
  const std::string a = rgb ? WriteRgb("a.tif", -40, 40, 80, 60, 1, pattern)
                            : Write("a.tif", -40, 40, 80, 60, 1, Plane);
  const auto patch = [](double lat, double lon) { return 5000 + lat - lon; };
  const std::string b =
      rgb ? WriteRgb("b.tif", 5, 15, 10, 10, 0.5, [](double lat, double) { return 200 - 3 * lat; })
          : Write("b.tif", 5, 15, 10, 10, 0.5, patch);
  PyramidBuildOptions o = Options(variant == 1 ? "both.sqlite" : "both");
  if (variant == 1) o.store = StoreFormat::kArchive;
  if (variant == 2) {
    o.elevation_type = TileDataType::kInt16;
    o.encoding = TileEncoding::kPng;
  }
  if (rgb) {
    o.imagery = true;
    o.encoding = TileEncoding::kPng;
  }
  o.max_level = 4;
  const auto ab = RasterMosaic::Open({{a}, {b}});
  BuildPyramid(*ab, Body(), Mapping(), o);
  const std::string both = o.output;
  o.output = Path(variant == 1 ? "added.sqlite" : "added");
  const auto only_a = RasterMosaic::Open({{a}});
  BuildPyramid(*only_a, Body(), Mapping(), o);
  const auto before = Tiles(o.output);
  PyramidAddOptions ao;
  ao.pyramid = o.output;
  ao.inputs = {{b}};
  ao.threads = 2;
  const AddResult r = AddToPyramid(ao);
  EXPECT_TRUE(r.changed);
  EXPECT_FALSE(r.full_rebuild);
  const auto after = Tiles(o.output);
  if (variant == 1) {
    std::ifstream x(both, std::ios::binary), y(o.output, std::ios::binary);
    const std::string bx((std::istreambuf_iterator<char>(x)), {}),
        by((std::istreambuf_iterator<char>(y)), {});
    EXPECT_TRUE(bx == by) << "archives differ";
  } else {
    EXPECT_EQ(Tiles(both), after);
    std::ifstream x(both + "/manifest.json"), y(o.output + "/manifest.json");
    const std::string mx((std::istreambuf_iterator<char>(x)), {}),
        my((std::istreambuf_iterator<char>(y)), {});
    EXPECT_EQ(mx, my);
  }
  EXPECT_TRUE(VerifyPyramid(*TileStore::Open(o.output)).empty());
  // Tiles away from B kept their bytes; the changed ones lie over B.
  std::size_t kept = 0, changed = 0;
  for (const auto& [id, bytes] : before) {
    if (after.at(id) == bytes) {
      ++kept;
    } else {
      ++changed;
    }
  }
  EXPECT_GT(kept, before.size() / 2);
  EXPECT_GT(changed, 0u);
  EXPECT_EQ(r.tiles_kept + r.tiles_written, after.size());
  // Only the deepest tiles B meets are resampled, int16 and RGB too (their
  // tiles hold the rounded interiors the build used).
  EXPECT_LT(r.resampled, before.size() / 4);
  // Again: nothing changes.
  const AddResult again = AddToPyramid(ao);
  EXPECT_FALSE(again.changed);
  EXPECT_EQ(again.already_applied, std::vector<std::string>{b});
  EXPECT_EQ(Tiles(o.output), after);
}

INSTANTIATE_TEST_SUITE_P(Stores, AddTest, ::testing::Values(0, 1, 2, 3));

TEST_F(MosaicTest, AddRefusesAMissingOrChangedInput) {
  const std::string a = Write("a.tif", -40, 40, 40, 40, 1, Plane);
  const std::string b = Write("b.tif", 0, 10, 10, 10, 1, Plane);
  PyramidBuildOptions o = Options("p");
  o.max_level = 2;
  BuildPyramid(*RasterMosaic::Open({{a}}), Body(), Mapping(), o);
  fs::rename(a, a + ".moved");
  PyramidAddOptions ao;
  ao.pyramid = o.output;
  ao.inputs = {{b}};
  try {
    AddToPyramid(ao);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "input 1 of '" + o.output + "', '" + a +
                                         "', is missing (add reopens every input by its "
                                         "recorded path)");
  }
  // Same size, other bytes.
  Write("a.tif", -40, 40, 40, 40, 1, [](double lat, double lon) { return Plane(lat, lon) + 1; });
  try {
    AddToPyramid(ao);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'" + a + "', has changed since it was applied"),
              std::string::npos)
        << e.what();
  }
  fs::remove(a);
  fs::rename(a + ".moved", a);
  EXPECT_TRUE(AddToPyramid(ao).changed);
}

}  // namespace
}  // namespace planet
