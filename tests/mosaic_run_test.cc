// Mosaics with VRT semantics: a file cut into pieces on its grid builds the
// file's pyramid byte for byte (ETOPO5 and the Blue Marble cut into four
// aligned and ten irregular pieces, one across the antimeridian, pole rows
// cut; int16, float32, RGB; directory and archive; `add` of a piece), and
// pieces on different grids join without a step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "planet/mosaic.h"
#include "planet/pyramid.h"
#include "planet/store.h"
#include "raster_block.h"
#include "temp_dir.h"
#include "test_pyramid.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::TempDirTest;

// A raster's samples as the file has them (one double per sample), and its
// grid.
struct Samples {
  int width = 0, height = 0, channels = 1;
  GeoReference geo;
  std::vector<double> values;
  double at(int x, int y, int c) const {
    return values[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

Samples ReadSamples(const std::string& path, const RasterOpenOptions& options = {}) {
  const auto source = RasterSource::Open(path, options);
  const RasterSpec& s = source->spec();
  Samples out;
  out.width = s.width;
  out.height = s.height;
  out.channels = s.channels;
  out.geo = s.geo;
  out.values.resize(static_cast<std::size_t>(s.width) * s.height * s.channels);
  for (int y = 0; y < s.height; ++y) {
    for (int x = 0; x < s.width; ++x) {
      const auto block = source->Block(x, y);
      const unsigned char* p = block->PixelBytes(x, y);
      for (int c = 0; c < s.channels; ++c) {
        double v = 0;
        if (s.type == SampleType::kUInt8) {
          v = p[c];
        } else if (s.type == SampleType::kInt16) {
          std::int16_t i;
          std::memcpy(&i, p + 2 * c, 2);
          v = i;
        } else {
          ADD_FAILURE() << "unexpected sample type";
        }
        out.values[(static_cast<std::size_t>(y) * s.width + x) * s.channels + c] = v;
      }
    }
  }
  return out;
}

// A piece: columns [x0, x0 + w) modulo the width (so a piece may wrap
// across the antimeridian) and rows [y0, y0 + h).
struct Piece {
  int x0, y0, w, h;
  double nudge = 0;  // pixels added to its west edge (within the grid's 1e-6 pixel tolerance)
};

enum class Kind { kInt16, kFloat32, kRgb };

class MosaicRunTest : public TempDirTest {
 protected:
  static const Samples& Etopo() {
    static const Samples s = ReadSamples(std::string(PLANET_DATA_DIR) + "/etopo5.tif");
    return s;
  }
  static const Samples& Marble() {
    static const Samples s = [] {
      RasterOpenOptions o;
      o.extent = Extent{};
      return ReadSamples(std::string(PLANET_DATA_DIR) + "/marble_bluemarble.jpg", o);
    }();
    return s;
  }

  // Writes `piece` of `all` as a GeoTIFF of `kind` on the file's grid
  // (float32: ETOPO5's values, those below -6000 m as nodata -9999).
  std::string WritePiece(const std::string& name, const Samples& all, const Piece& piece,
                         Kind kind) {
    testing::TestTiff t;
    t.width = piece.w;
    t.height = piece.h;
    t.channels = all.channels;
    t.west = all.geo.west + (piece.x0 + piece.nudge) * all.geo.lon_step;
    t.north = all.geo.north - piece.y0 * all.geo.lat_step;
    t.lon_step = all.geo.lon_step;
    t.lat_step = all.geo.lat_step;
    t.rows_per_strip = 16;
    switch (kind) {
      case Kind::kInt16:
        t.bits = 16;
        t.sample_format = SAMPLEFORMAT_INT;
        break;
      case Kind::kFloat32:
        t.nodata = "-9999";
        break;
      case Kind::kRgb:
        t.bits = 8;
        t.sample_format = SAMPLEFORMAT_UINT;
        break;
    }
    t.values.reserve(static_cast<std::size_t>(piece.w) * piece.h * all.channels);
    for (int y = piece.y0; y < piece.y0 + piece.h; ++y) {
      for (int i = 0; i < piece.w; ++i) {
        const int x = (piece.x0 + i) % all.width;
        for (int c = 0; c < all.channels; ++c) {
          const double v = all.at(x, y, c);
          t.values.push_back(kind == Kind::kFloat32 && v < -6000 ? -9999 : v);
        }
      }
    }
    const std::string path = Path(name);
    testing::WriteTestTiff(path, t);
    return path;
  }

  std::vector<MosaicInput> WritePieces(const Samples& all, const std::vector<Piece>& pieces,
                                       Kind kind) {
    std::vector<MosaicInput> inputs;
    for (std::size_t k = 0; k < pieces.size(); ++k) {
      inputs.push_back({WritePiece("piece" + std::to_string(k) + ".tif", all, pieces[k], kind)});
    }
    return inputs;
  }

  PyramidBuildOptions Options(const std::string& out, Kind kind, int max_level,
                              StoreFormat store = StoreFormat::kDirectory) const {
    PyramidBuildOptions o;
    o.output = Path(out);
    o.layout = {64, 1};
    o.threads = 2;
    o.max_level = max_level;
    o.store = store;
    if (kind == Kind::kRgb) {
      o.imagery = true;
      o.encoding = TileEncoding::kPng;
    }
    return o;
  }

  static std::map<std::uint64_t, std::vector<std::uint8_t>> Tiles(const std::string& pyramid) {
    return testing::TileBytes(pyramid);
  }

  // How many tiles of `a` differ from `b`'s (missing ones count).
  static std::size_t Differing(const std::map<std::uint64_t, std::vector<std::uint8_t>>& a,
                               const std::map<std::uint64_t, std::vector<std::uint8_t>>& b) {
    std::size_t n = a.size() > b.size() ? a.size() - b.size() : b.size() - a.size();
    for (const auto& [id, bytes] : a) {
      const auto it = b.find(id);
      if (it != b.end() && it->second != bytes) ++n;
    }
    return n;
  }
};

// A raster cut at column w and row h (by default its middle ones).
std::vector<Piece> AlignedFour(const Samples& s, int w = 0, int h = 0) {
  if (w == 0) w = s.width / 2;
  if (h == 0) h = s.height / 2;
  return {{0, 0, w, h}, {w, 0, s.width - w, h}, {0, h, w, s.height - h},
          {w, h, s.width - w, s.height - h}};
}

// Ten irregular pieces of a global raster in three column blocks (columns
// counted from `shift` west of the file's column 0, so that the first block
// straddles the antimeridian); the first block's pole row is a piece of its
// own, the second block's south pole row too.
std::vector<Piece> IrregularTen(const Samples& s) {
  const int W = s.width, H = s.height;
  const int shift = W * 150 / 4320;
  const int a = W * 1300 / 4320, b = W * 2900 / 4320, c = W * 3600 / 4320;
  auto col = [&](int x) { return ((x - shift) % W + W) % W; };
  const int r1 = H * 700 / 2161, r2 = H * 500 / 2161, r3 = H * 1500 / 2161, r4 = H * 1200 / 2161;
  return {
      {col(0), 0, a, 1},          {col(0), 1, a, r1 - 1},     {col(0), r1, a, H - r1},
      {col(a), 0, b - a, r2},     {col(a), r2, b - a, r3 - r2}, {col(a), r3, b - a, H - 1 - r3},
      {col(a), H - 1, b - a, 1},  {col(b), 0, W - b, r4},     {col(b), r4, c - b, H - r4},
      {col(c), r4, W - c, H - r4},
  };
}

TEST_F(MosaicRunTest, PiecesOnOneGridAreOneSource) {
  const std::vector<MosaicInput> inputs = WritePieces(Etopo(), AlignedFour(Etopo()), Kind::kInt16);
  const auto m = RasterMosaic::Open(inputs);
  ASSERT_EQ(m->source_count(), 1u);
  const MosaicInputInfo& run = m->source_info(0);
  EXPECT_EQ(run.spec.width, 4320);
  EXPECT_EQ(run.spec.height, 2161);
  EXPECT_EQ(run.spec.geo.west, Etopo().geo.west);  // to the bit
  EXPECT_EQ(run.spec.geo.north, Etopo().geo.north);
  EXPECT_EQ(run.spec.type, SampleType::kInt16);     // the pieces' own samples
  EXPECT_TRUE(run.global);
  // Every pixel is the file's.
  const auto raster = m->AcquireSource(0);
  for (const auto& [x, y] : {std::pair{0, 0}, {2159, 1079}, {2160, 1080}, {4319, 2160}, {1234, 567}}) {
    EXPECT_EQ(raster->PixelValues(x, y)[0], Etopo().at(x, y, 0)) << x << " " << y;
  }
  // The irregular pieces also make one wrapping raster with the file's origin.
  const std::vector<Piece> ten = IrregularTen(Etopo());
  std::vector<MosaicInput> irregular;
  for (std::size_t k = 0; k < ten.size(); ++k) {
    irregular.push_back({WritePiece("ten" + std::to_string(k) + ".tif", Etopo(), ten[k], Kind::kInt16)});
  }
  const auto mi = RasterMosaic::Open(irregular);
  ASSERT_EQ(mi->source_count(), 1u);
  EXPECT_EQ(mi->source_info(0).spec.geo.west, Etopo().geo.west);
  EXPECT_EQ(mi->source_info(0).spec.width, 4320);
  const auto ri = mi->AcquireSource(0);
  for (const auto& [x, y] : {std::pair{0, 0}, {4319, 0}, {4200, 1}, {100, 2160}, {3000, 1500}}) {
    EXPECT_EQ(ri->PixelValues(x, y)[0], Etopo().at(x, y, 0)) << x << " " << y;
  }
  // A piece on another grid (half a pixel off) is a source of its own.
  const Samples& e = Etopo();
  testing::TestTiff off;
  off.width = off.height = 8;
  off.west = e.geo.west + 0.5 * e.geo.lon_step;
  off.north = 10;
  off.lon_step = e.geo.lon_step;
  off.lat_step = e.geo.lat_step;
  off.values.assign(64, 5);
  testing::WriteTestTiff(Path("off.tif"), off);
  std::vector<MosaicInput> with_off = inputs;
  with_off.push_back({Path("off.tif")});
  EXPECT_EQ(RasterMosaic::Open(with_off)->source_count(), 2u);
}

// Pixels no piece covers are no data, however the run holds its pixels:
// the pieces' int16 samples with their nodata code; float32 values (NaN)
// when the pieces have no nodata value or decode differently; NaN in
// float32 samples. Where pieces overlap, the higher-ranked one's valid
// pixels win and its nodata pixels show the one beneath.
TEST_F(MosaicRunTest, PixelsNoPieceCoversAreNoData) {
  auto write = [&](const std::string& name, int x0, int w, double value, Kind kind,
                   std::optional<std::string> nodata) {
    testing::TestTiff t;
    t.width = w;
    t.height = 4;
    t.west = x0 * 0.5;
    t.north = 10;
    t.lon_step = t.lat_step = 0.5;
    if (kind == Kind::kInt16) {
      t.bits = 16;
      t.sample_format = SAMPLEFORMAT_INT;
    }
    t.nodata = nodata;
    t.values.assign(static_cast<std::size_t>(w) * 4, value);
    if (nodata) t.values[0] = std::stod(*nodata);  // its first pixel is no data
    testing::WriteTestTiff(Path(name), t);
    return MosaicInput{Path(name)};
  };
  struct Case {
    Kind kind;
    std::optional<std::string> nodata_a, nodata_b;
    SampleType held;
  };
  for (const Case& c : {Case{Kind::kInt16, "-32768", "-32768", SampleType::kInt16},
                        Case{Kind::kInt16, std::nullopt, std::nullopt, SampleType::kFloat32},
                        Case{Kind::kInt16, "-32768", "-1", SampleType::kFloat32},
                        Case{Kind::kFloat32, "-9999", "-9999", SampleType::kFloat32}}) {
    // a: columns 0..9, b: columns 6..13 (overlapping a's 6..9), c: 20..23.
    const MosaicInput a = write("a.tif", 0, 10, 1, c.kind, c.nodata_a);
    const MosaicInput b = write("b.tif", 6, 8, 2, c.kind, c.nodata_b);
    const MosaicInput d = write("c.tif", 20, 4, 3, c.kind, c.nodata_a);
    const auto m = RasterMosaic::Open({a, b, d});  // later first: c, b, a
    ASSERT_EQ(m->source_count(), 1u);
    const auto r = m->AcquireSource(0);
    EXPECT_EQ(r->spec().type, c.held);
    EXPECT_EQ(r->spec().width, 24);
    const auto v = [&](int x) { return r->PixelValues(x, 1)[0]; };
    EXPECT_EQ(v(1), 1.0f);
    EXPECT_EQ(v(7), 2.0f);   // b wins over a
    EXPECT_EQ(v(13), 2.0f);
    EXPECT_TRUE(std::isnan(v(15)));  // between b and c
    EXPECT_EQ(v(21), 3.0f);
    if (c.nodata_a) EXPECT_TRUE(std::isnan(r->PixelValues(0, 0)[0]));  // a's own nodata
    if (c.nodata_b) EXPECT_EQ(r->PixelValues(6, 0)[0], 1.0f);  // b's nodata shows a
  }
}

struct CutCase {
  const char* name;
  Kind kind;
  bool irregular;
  StoreFormat store;
  int max_level;
};

void PrintTo(const CutCase& c, std::ostream* os) { *os << c.name; }

class CutTest : public MosaicRunTest, public ::testing::WithParamInterface<CutCase> {};

// A file cut into pieces builds the file's pyramid, every tile's bytes.
TEST_P(CutTest, PiecesBuildTheFilesPyramid) {
  const CutCase& c = GetParam();
#ifdef PLANET_TEST_SANITIZED
  // Instrumented builds run ~10x slower: level 5 runs in the normal build.
  if (c.max_level > 4) GTEST_SKIP() << "level " << c.max_level << " runs in the normal build";
#endif
  const Samples& all = c.kind == Kind::kRgb ? Marble() : Etopo();
  const std::vector<Piece> pieces = c.irregular ? IrregularTen(all) : AlignedFour(all);
  // The whole file, written as the pieces are (the same samples and grid).
  const std::string whole = WritePiece("whole.tif", all, {0, 0, all.width, all.height}, c.kind);
  std::vector<MosaicInput> inputs = WritePieces(all, pieces, c.kind);
  std::reverse(inputs.begin(), inputs.end());  // order does not matter
  const std::string ext = c.store == StoreFormat::kArchive ? ".sqlite" : "";
  PyramidBuildOptions o = Options("whole" + ext, c.kind, c.max_level, c.store);
  BuildPyramid(*RasterMosaic::Open({{whole}}), Body(), Mapping(), o);
  o.output = Path("pieces" + ext);
  const auto m = RasterMosaic::Open(inputs);
  ASSERT_EQ(m->source_count(), 1u);
  BuildPyramid(*m, Body(), Mapping(), o);
  const auto a = Tiles(Path("whole" + ext)), b = Tiles(Path("pieces" + ext));
  EXPECT_EQ(a.size(), TileStore::Open(Path("whole" + ext))->manifest().total_tiles());
  EXPECT_EQ(Differing(a, b), 0u) << "of " << a.size() << " tiles";
  EXPECT_TRUE(VerifyPyramid(*TileStore::Open(Path("pieces" + ext))).empty());
}

INSTANTIATE_TEST_SUITE_P(
    Cuts, CutTest,
    ::testing::Values(CutCase{"AlignedInt16Level2", Kind::kInt16, false, StoreFormat::kDirectory, 2},
                      CutCase{"AlignedInt16Level5", Kind::kInt16, false, StoreFormat::kDirectory, 5},
                      CutCase{"AlignedInt16Archive", Kind::kInt16, false, StoreFormat::kArchive, 3},
                      CutCase{"IrregularInt16", Kind::kInt16, true, StoreFormat::kDirectory, 3},
                      CutCase{"IrregularInt16Archive", Kind::kInt16, true, StoreFormat::kArchive, 4},
                      CutCase{"AlignedFloat32", Kind::kFloat32, false, StoreFormat::kDirectory, 3},
                      CutCase{"IrregularFloat32", Kind::kFloat32, true, StoreFormat::kDirectory, 4},
                      CutCase{"AlignedRgb", Kind::kRgb, false, StoreFormat::kDirectory, 3},
                      CutCase{"IrregularRgb", Kind::kRgb, true, StoreFormat::kArchive, 4}),
    [](const ::testing::TestParamInfo<CutCase>& i) { return std::string(i.param.name); });

// The shipped ETOPO5 file itself (PixelIsPoint, tiled, deflate) and its
// four pieces written as int16 GeoTIFFs give the same pyramid.
TEST_F(MosaicRunTest, PiecesBuildTheShippedFilesPyramid) {
  PyramidBuildOptions o = Options("file", Kind::kInt16, 3);
  BuildPyramid(*RasterSource::Open(std::string(PLANET_DATA_DIR) + "/etopo5.tif"), Body(), Mapping(), o);
  o.output = Path("pieces");
  BuildPyramid(*RasterMosaic::Open(WritePieces(Etopo(), AlignedFour(Etopo()), Kind::kInt16)), Body(),
               Mapping(), o);
  const auto a = Tiles(Path("file")), b = Tiles(Path("pieces"));
  EXPECT_EQ(Differing(a, b), 0u) << "of " << a.size() << " tiles";
}

// `add` of the last piece to a pyramid of the others gives the file's
// pyramid: the tiles within the filter's reach of the new piece are made
// again, the others keep their bytes. The cuts lie a pixel east and south
// of the tile edges at longitude 0 and the equator, so that the bicubic
// taps of tiles that do not meet the new piece read it.
TEST_F(MosaicRunTest, AddingTheLastPieceGivesTheFilesPyramid) {
  for (const Kind kind : {Kind::kInt16, Kind::kRgb}) {
    const Samples& all = kind == Kind::kRgb ? Marble() : Etopo();
    const std::string whole = WritePiece("whole.tif", all, {0, 0, all.width, all.height}, kind);
    // The first column east of longitude 0, the first row south of the equator.
    const int cut_x = static_cast<int>(std::floor(-all.geo.west / all.geo.lon_step)) + 1;
    const int cut_y = static_cast<int>(std::floor(all.geo.north / all.geo.lat_step)) + 1;
    std::vector<MosaicInput> inputs = WritePieces(all, AlignedFour(all, cut_x, cut_y), kind);
    PyramidBuildOptions o = Options("whole", kind, 3);
    o.resample.filter = ResampleFilter::kBicubic;
    BuildPyramid(*RasterMosaic::Open({{whole}}), Body(), Mapping(), o);
    o.output = Path("three");
    const MosaicInput last = inputs.back();
    inputs.pop_back();
    BuildPyramid(*RasterMosaic::Open(inputs), Body(), Mapping(), o);
    const auto before = Tiles(Path("three"));
    PyramidAddOptions ao;
    ao.pyramid = Path("three");
    ao.inputs = {last};
    ao.threads = 2;
    const AddResult r = AddToPyramid(ao);
    EXPECT_TRUE(r.changed);
    const auto a = Tiles(Path("whole")), b = Tiles(Path("three"));
    EXPECT_EQ(Differing(a, b), 0u) << "of " << a.size() << " tiles";
    EXPECT_GT(r.tiles_kept, 0u);
    fs::remove_all(Path("whole"));
    fs::remove_all(Path("three"));
  }
}

// `add` of a piece that moves its run's raster (the last strip of a
// wrapping raster: the box from the second strip's west edge becomes a
// wrapping raster from -180; latitudes -60..60, so that the new strip's
// reach is not every longitude) remakes the tiles of the pieces that moved
// too: the pyramid of all three again. The second strip's west edge is
// 9e-7 pixel off the grid (within its tolerance), so that the two origins
// give other values, not only other bits.
TEST_F(MosaicRunTest, AddingAPieceThatMovesItsRunGivesTheBuildOfAll) {
  const Samples& all = Etopo();
  const int y0 = all.height / 6, h = all.height * 2 / 3;  // latitudes about -60..60
  const std::vector<Piece> strips = {{0, y0, 1000, h},
                                     {1000, y0, 2000, h, 9e-7},
                                     {3000, y0, all.width - 3000, h}};
  std::vector<MosaicInput> inputs = WritePieces(all, strips, Kind::kInt16);
  PyramidBuildOptions o = Options("all", Kind::kInt16, 3);
  BuildPyramid(*RasterMosaic::Open({inputs[1], inputs[2], inputs[0]}), Body(), Mapping(), o);
  o.output = Path("two");
  const auto two = RasterMosaic::Open({inputs[1], inputs[2]});
  ASSERT_EQ(two->source_count(), 1u);
  EXPECT_NE(two->source_info(0).spec.geo.west, all.geo.west);  // the box starts at strip 1
  BuildPyramid(*two, Body(), Mapping(), o);
  PyramidAddOptions ao;
  ao.pyramid = Path("two");
  ao.inputs = {inputs[0]};
  ao.threads = 2;
  const AddResult r = AddToPyramid(ao);
  EXPECT_TRUE(r.changed);
  const auto a = Tiles(Path("all")), b = Tiles(Path("two"));
  EXPECT_EQ(Differing(a, b), 0u) << "of " << a.size() << " tiles";
}

// Pieces on different grids (another resolution; an origin a fraction of a
// pixel off) join without a step: where both reach, the mosaic's value
// lies between the two pieces' own resampled values there.
TEST_F(MosaicRunTest, PiecesOnDifferentGridsJoinWithinTheirValues) {
  const auto f = [](double lat, double lon) { return 1000 + 40 * lat + 25 * std::sin(lon * 0.7) * lon; };
  auto write = [&](const std::string& name, double west, double north, int w, int h, double step) {
    testing::TestTiff t;
    t.width = w;
    t.height = h;
    t.west = west;
    t.north = north;
    t.lon_step = t.lat_step = step;
    t.rows_per_strip = h;
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) t.values.push_back(f(north - (j + 0.5) * step, west + (i + 0.5) * step));
    }
    testing::WriteTestTiff(Path(name), t);
    return Path(name);
  };
  struct Case {
    double east_step;  // degrees
    double overlap;    // east's pixels west of lon 10, where the west piece ends
    int level;         // 3: footprints of a few input pixels; 5: bilinear taps
  };
  for (const Case cs : {Case{0.25, 1.5, 3}, Case{0.25, 1.5, 5}, Case{0.1, 2.37, 3}, Case{0.1, 2.37, 5}}) {
    const std::string west = write("w.tif", 0, 20, 100, 200, 0.1);  // lon 0..10
    const double e0 = 10 - cs.overlap * cs.east_step;
    const std::string east =
        write("e.tif", e0, 20, static_cast<int>(10 / cs.east_step), static_cast<int>(20 / cs.east_step),
              cs.east_step);
    PyramidBuildOptions o = Options("w", Kind::kFloat32, cs.level);
    BuildPyramid(*RasterMosaic::Open({{west}}), Body(), Mapping(), o);
    o.output = Path("e");
    BuildPyramid(*RasterMosaic::Open({{east}}), Body(), Mapping(), o);
    o.output = Path("both");
    const auto m = RasterMosaic::Open({{west}, {east}});
    ASSERT_EQ(m->source_count(), 2u);
    BuildPyramid(*m, Body(), Mapping(), o);
    const auto sw = TileStore::Open(Path("w")), se = TileStore::Open(Path("e")),
               sb = TileStore::Open(Path("both"));
    std::size_t both_cover = 0;
    for (const std::uint64_t id : sb->TileIds(cs.level)) {
      const TileKey key = TileKey::FromId(id);
      const TileImage b = *sb->ReadTile(key);
      const std::optional<TileImage> w = sw->ReadTile(key), e = se->ReadTile(key);
      for (std::size_t k = 0; k < b.values.size(); ++k) {
        const float vw = w ? w->values[k] : NAN, ve = e ? e->values[k] : NAN, vb = b.values[k];
        if (std::isnan(vw) && std::isnan(ve)) continue;
        ASSERT_FALSE(std::isnan(vb)) << key.ToString() << " " << k;
        if (std::isnan(vw) || std::isnan(ve)) {
          // One side only: near the cut, the mosaic is that side's value
          // (the other side's pixels fill any part of its footprint the
          // first leaves uncovered, within the range of both).
          continue;
        }
        ++both_cover;
        const float lo = std::min(vw, ve), hi = std::max(vw, ve);
        EXPECT_GE(vb, lo - 1e-3f * std::fabs(lo)) << key.ToString() << " " << k;
        EXPECT_LE(vb, hi + 1e-3f * std::fabs(hi)) << key.ToString() << " " << k;
      }
    }
    EXPECT_GT(both_cover, 50u);
    for (const char* p : {"w", "e", "both"}) fs::remove_all(Path(p));
  }
}

}  // namespace
}  // namespace planet
