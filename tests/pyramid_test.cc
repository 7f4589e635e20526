// The pyramid build: level choice, tile sets, borders copied across all 12
// cube edges, nodata-aware mips, sampling.
#include "planet/pyramid.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "pyramid_build.h"
#include "temp_dir.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("planet_pyramid_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The manifest's input checksum is zlib's CRC-32 (docs/formats.md), also
// for a file longer than one of FileCrc32's reads.
TEST(Pyramid, InputChecksumIsZlibCrc32) {
  const fs::path d = TempDir("crc");
  auto crc_of = [&](const std::string& bytes) {
    const fs::path p = d / "input.bin";
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::uint64_t size = 0;
    const std::string crc = detail::FileCrc32(p.string(), &size);
    EXPECT_EQ(size, bytes.size());
    return crc;
  };
  EXPECT_EQ(crc_of("123456789"), "cbf43926");  // the CRC-32 check value
  EXPECT_EQ(crc_of(""), "00000000");
  // 9 MiB + 7 bytes of pseudo-random bytes against a bitwise CRC-32
  // (reflected polynomial 0xedb88320, initial and final complement).
  std::string bytes((std::size_t(9) << 20) + 7, '\0');
  std::uint32_t state = 12345;
  for (char& c : bytes) {
    state = state * 1664525u + 1013904223u;
    c = static_cast<char>(state >> 24);
  }
  std::uint32_t crc = 0xffffffffu;
  for (const char c : bytes) {
    crc ^= static_cast<unsigned char>(c);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  char want[16];
  std::snprintf(want, sizeof want, "%08x", static_cast<unsigned>(~crc));
  EXPECT_EQ(crc_of(bytes), want);
  fs::remove_all(d);
}

TEST(Pyramid, ChoosesTheFirstLevelAsFineAsTheInput) {
  GeoReference geo;
  geo.lat_step = geo.lon_step = 1.0 / 12;  // ETOPO5: 1.454e-3 rad
  // Gnomonic: the largest pixel is at the face centre, 2 / (N 2^L) rad.
  const Mapping gnomonic(MappingMethod::kGnomonic);
  EXPECT_NEAR(MaxPixelAngle(gnomonic, 256, 0), 2.0 / 256, 1e-6);
  EXPECT_EQ(ChooseMaxLevel(geo, gnomonic, 256), 3);  // 2/(256*8) = 9.8e-4 <= 1.45e-3 < 1.95e-3
  EXPECT_EQ(ChooseMaxLevel(geo, gnomonic, 64), 5);
  geo.lat_step = geo.lon_step = 90;
  EXPECT_EQ(ChooseMaxLevel(geo, gnomonic, 256), 0);
  // QSC (equal area) evens pixels out: its largest lies between the side of
  // an average pixel (a face is 4 pi / 6 sr) and the gnomonic centre's.
  const double qsc = MaxPixelAngle(Mapping(MappingMethod::kQsc), 256, 2);
  EXPECT_GT(qsc, std::sqrt(4 * 3.14159265358979 / 6) / (256 * 4));
  EXPECT_LT(qsc, MaxPixelAngle(gnomonic, 256, 2));
}

TEST(Pyramid, GlobalTileSetsAreCompleteAndRegionalOnesHaveAncestors) {
  const auto all = PyramidTiles(Body(), Mapping(), Extent{}, true, 2);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].size(), 6u);
  EXPECT_EQ(all[1].size(), 24u);
  EXPECT_EQ(all[2].size(), 96u);
  const auto some = PyramidTiles(Body(), Mapping(), Extent{-10, -10, 10, 10}, false, 3);
  EXPECT_LT(some[3].size(), 384u);
  EXPECT_GT(some[3].size(), 0u);
  for (int l = 1; l <= 3; ++l) {
    EXPECT_TRUE(std::is_sorted(some[l].begin(), some[l].end()));
    for (const TileKey& t : some[l]) {
      EXPECT_TRUE(std::binary_search(some[l - 1].begin(), some[l - 1].end(), t.parent()));
      EXPECT_EQ(t.face(), 0);  // the region lies on face 0
    }
  }
}

// Border pixels copy from the edge (or corner) neighbour that tile.h names,
// and interior pixels from the tile itself, on every tile edge of level 1
// and 2, which includes all 12 cube edges from both sides.
TEST(Pyramid, BorderSourcesAreTheEdgeAndCornerNeighbours) {
  const TileLayout layout{64, 2};
  const int n = 64, b = 2;
  std::set<std::pair<Face, Face>> cube_edges;
  for (int level : {1, 2}) {
    const std::uint32_t side = 1u << level;
    for (Face f = 0; f < 6; ++f) {
      for (std::uint32_t y = 0; y < side; ++y) {
        for (std::uint32_t x = 0; x < side; ++x) {
          const TileKey t(f, level, x, y);
          const auto in = BorderSourcePixel(t, layout, b + 5, b + 7);
          EXPECT_EQ(in.source, t);
          EXPECT_EQ(in.x, 5);
          EXPECT_EQ(in.y, 7);
          for (int d = 0; d < b; ++d) {  // depth into the border
            for (int a : {b, b + 17, b + n - 1}) {  // along the edge
              const BorderSource l = BorderSourcePixel(t, layout, d, a);
              const BorderSource r = BorderSourcePixel(t, layout, n + 2 * b - 1 - d, a);
              const BorderSource top = BorderSourcePixel(t, layout, a, d);
              const BorderSource bot = BorderSourcePixel(t, layout, a, n + 2 * b - 1 - d);
              EXPECT_EQ(l.source, t.EdgeNeighbor(TileEdge::kLeft)) << t.ToString();
              EXPECT_EQ(r.source, t.EdgeNeighbor(TileEdge::kRight)) << t.ToString();
              EXPECT_EQ(top.source, t.EdgeNeighbor(TileEdge::kTop)) << t.ToString();
              EXPECT_EQ(bot.source, t.EdgeNeighbor(TileEdge::kBottom)) << t.ToString();
              for (const auto* s : {&l, &r, &top, &bot}) {
                if (s->source.face() != f) cube_edges.insert({std::min(f, s->source.face()), std::max(f, s->source.face())});
              }
            }
          }
          // Corner pixels: the corner neighbour where four tiles meet.
          const int far = n + 2 * b - 1;
          const std::pair<int, int> corners[4] = {{0, 0}, {far, 0}, {far, far}, {0, far}};
          for (int c = 0; c < 4; ++c) {
            const auto cn = t.CornerNeighbor(static_cast<TileCorner>(c));
            const BorderSource s = BorderSourcePixel(t, layout, corners[c].first, corners[c].second);
            if (cn) {
              EXPECT_EQ(s.source, *cn) << t.ToString() << " corner " << c;
            } else {  // cube corner: one of the two edge neighbours there
              const TileEdge e1 = (c == 0 || c == 3) ? TileEdge::kLeft : TileEdge::kRight;
              const TileEdge e2 = c < 2 ? TileEdge::kTop : TileEdge::kBottom;
              EXPECT_TRUE(s.source == t.EdgeNeighbor(e1) || s.source == t.EdgeNeighbor(e2))
                  << t.ToString() << " corner " << c;
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(cube_edges.size(), 12u);
}

// A border pixel and the pixel it copies are the same place: their centres'
// directions are within a pixel of each other (gnomonic, where the plane
// beyond a face edge projects onto the neighbour face).
TEST(Pyramid, BorderSourcesLieWhereTheBorderPixelIs) {
  const TileLayout layout{64, 3};
  const int level = 1, size = 70;
  const double pixel = 2.0 / (64 * 2);
  for (Face f = 0; f < 6; ++f) {
    for (std::uint32_t y = 0; y < 2; ++y) {
      for (std::uint32_t x = 0; x < 2; ++x) {
        const TileKey t(f, level, x, y);
        for (int j = 0; j < size; ++j) {
          for (int i = 0; i < size; ++i) {
            const bool past_u = i < 3 || i >= 67, past_v = j < 3 || j >= 67;
            if (!past_u && !past_v) continue;
            const double s = (x + (i + 0.5 - 3) / 64) / 2, tt = (y + (j + 0.5 - 3) / 64) / 2;
            const double u = SToU(s), v = TToV(tt);
            if ((std::fabs(u) > 1) && (std::fabs(v) > 1)) continue;  // past a cube corner
            const Vec3 want = FaceUVToDirection(f, u, v);
            const BorderSource src = BorderSourcePixel(t, layout, i, j);
            const TileUVBounds bb = GetTileUVBounds(src.source);
            const double su = bb.u_min + (src.x + 0.5) * (bb.u_max - bb.u_min) / 64;
            const double sv = bb.v_max - (src.y + 0.5) * (bb.v_max - bb.v_min) / 64;
            const Vec3 got = FaceUVToDirection(src.source.face(), su, sv);
            const double dot = want.x * got.x + want.y * got.y + want.z * got.z;
            ASSERT_LT(std::acos(std::min(1.0, dot)), 3.5 * pixel)
                << t.ToString() << " pixel " << i << "," << j;
          }
        }
      }
    }
  }
}

// Builds a small pyramid of a synthetic regional GeoTIFF with a nodata hole.
class SmallBuild : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    testing::TestTiff tif;
    tif.width = 80;
    tif.height = 80;
    tif.west = -20;
    tif.north = 20;
    tif.lon_step = tif.lat_step = 0.5;
    tif.nodata = "-9999";
    for (int j = 0; j < 80; ++j) {
      for (int i = 0; i < 80; ++i) {
        const bool hole = i >= 30 && i < 50 && j >= 30 && j < 50;
        tif.values.push_back(hole ? -9999 : 100.0 * std::sin(i * 0.2) + j);
      }
    }
    input_ = (dir_ / "in.tif").string();
    testing::WriteTestTiff(input_, tif);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // An int16 PNG build of the input: 64-pixel tiles, border 2.
  PyramidBuildOptions Int16Options(int max_level, double scale) const {
    PyramidBuildOptions o;
    o.layout = {64, 2};
    o.max_level = max_level;
    o.elevation_type = TileDataType::kInt16;
    o.encoding = TileEncoding::kPng;
    o.scale = scale;
    o.input_path = input_;
    return o;
  }
  fs::path dir_;
  std::string input_;
};

TEST_F(SmallBuild, MipsAreNodataAwareBoxFiltersAndBordersMatch) {
  auto src = RasterSource::Open(input_);
  PyramidBuildOptions o;
  o.output = (dir_ / "out").string();
  o.layout = {64, 1};
  o.max_level = 3;
  o.encoding = TileEncoding::kRaw;
  o.threads = 2;
  o.input_path = input_;
  const BuildResult r = BuildPyramid(*src, Body(), Mapping(), o);
  EXPECT_FALSE(r.manifest.global);
  auto store = TileStore::Open(o.output);
  EXPECT_TRUE(VerifyPyramid(*store).empty());
  int checked = 0, nan_parents = 0;
  for (int level = 0; level < 3; ++level) {
    for (std::uint64_t id : store->TileIds(level)) {
      const TileKey parent = TileKey::FromId(id);
      const auto p = store->ReadTile(parent);
      ASSERT_TRUE(p);
      for (const TileKey& c : parent.children()) {
        const auto ci = store->ReadTile(c);
        if (!ci) continue;
        const int ox = (c.x() - 2 * parent.x()) * 32, oy = (c.y() - 2 * parent.y()) * 32;
        for (int j = 0; j < 32; j += 3) {
          for (int i = 0; i < 32; i += 3) {
            float sum = 0;
            int count = 0;
            for (int dy = 0; dy < 2; ++dy) {
              for (int dx = 0; dx < 2; ++dx) {
                const float v = ci->at(1 + 2 * i + dx, 1 + 2 * j + dy);
                if (!std::isnan(v)) sum += v, ++count;
              }
            }
            const float got = p->at(1 + ox + i, 1 + oy + j);
            if (count == 0) {
              EXPECT_TRUE(std::isnan(got));
              ++nan_parents;
            } else {
              EXPECT_FLOAT_EQ(got, sum / count) << parent.ToString() << " " << i << "," << j;
            }
            ++checked;
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(nan_parents, 0);  // outside the region and in the hole
  // Sampling inside the region returns data, inside the hole none.
  const PyramidSample in = SamplePyramid(*store, 15, -15);
  EXPECT_TRUE(in.valid);
  EXPECT_FALSE(SamplePyramid(*store, 0.0, 0.0).valid);
  EXPECT_THROW(SamplePyramid(*store, 0, 0, 4), std::invalid_argument);
  // A sampler with a small cache gives the same values as one-off reads,
  // and places just either side of a tile edge (x = 4 of 8 at level 3, the
  // meridian on face 0 of the gnomonic cube) agree closely.
  PyramidSampler sampler(*store, 2);
  int valid = 0;
  for (int k = 0; k < 300; ++k) {
    const double lat = -19.5 + (k * 37 % 390) * 0.1, lon = -19.5 + (k * 53 % 390) * 0.1;
    const PyramidSample a = sampler.Sample(lat, lon), b = SamplePyramid(*store, lat, lon);
    ASSERT_EQ(a.valid, b.valid);
    ASSERT_EQ(a.location.tile, b.location.tile);
    if (a.valid) {
      EXPECT_EQ(a.values[0], b.values[0]);
      ++valid;
    }
  }
  EXPECT_GT(valid, 100);
  const PyramidSample w = sampler.Sample(15, -1e-9), e = sampler.Sample(15, 1e-9);
  EXPECT_NE(w.location.tile, e.location.tile);
  ASSERT_TRUE(w.valid && e.valid);
  EXPECT_NEAR(w.values[0], e.values[0], 1e-3);
}

TEST_F(SmallBuild, ThreadCountAndResumeDoNotChangeTheArchive) {
  auto src = RasterSource::Open(input_);
  PyramidBuildOptions o = Int16Options(3, 0.5);
  o.store = StoreFormat::kArchive;
  o.memory_budget = 1;  // interiors in temporary files
  auto build = [&](const std::string& name, int threads) {
    o.output = (dir_ / name).string();
    o.threads = threads;
    return BuildPyramid(*src, Body(), Mapping(MappingMethod::kQsc), o);
  };
  build("a.sqlite", 1);
  build("b.sqlite", 2);
  auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(bytes(dir_ / "a.sqlite"), bytes(dir_ / "b.sqlite"));
  // Existing output: refused, then replaced with force.
  EXPECT_THROW(build("a.sqlite", 2), std::invalid_argument);
  o.force = true;
  build("a.sqlite", 2);
  o.force = false;
  EXPECT_EQ(bytes(dir_ / "a.sqlite"), bytes(dir_ / "b.sqlite"));
  // An interrupted build (a staging area with some tiles) finishes the same.
  {
    const TileFormat f = o.tile_format();
    auto w = TileWriter::Create(StoreFormat::kArchive, f, StagingPath((dir_ / "c.sqlite").string()),
                                false);
    w->Put(TileKey(0, 0, 0, 0), EncodedTile{{1, 2, 3}, {}});  // would be wrong if kept blindly
    w->Flush();
  }
  EXPECT_THROW(build("c.sqlite", 2), std::invalid_argument);  // neither --resume nor --force
  o.resume = true;
  // The staging area lacks build.json: a resume refuses a build it cannot match.
  EXPECT_THROW(build("c.sqlite", 2), std::invalid_argument);
  o.resume = false;
  o.force = true;
  const BuildResult r = build("c.sqlite", 2);
  EXPECT_EQ(r.tiles_skipped, 0u);
  EXPECT_EQ(bytes(dir_ / "c.sqlite"), bytes(dir_ / "b.sqlite"));
}

}  // namespace
}  // namespace planet

namespace planet {
namespace {

double SrgbCodeToLinear(double code) {
  const double c = code / 255;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// Imagery mips average in linear light: a parent pixel's code is (within the
// 8-bit rounding of its children) the sRGB code of the mean linear value of
// the four children, not the mean of their codes.
TEST(Pyramid, ImageryMipsAverageInLinearLight) {
  const fs::path dir = TempDir("imagery");
  testing::TestTiff tif;
  tif.width = 512;
  tif.height = 256;
  tif.channels = 3;
  tif.bits = 8;
  tif.sample_format = SAMPLEFORMAT_UINT;
  tif.west = -180;
  tif.north = 90;
  tif.lon_step = tif.lat_step = 360.0 / 512;
  std::uint32_t seed = 12345;
  for (int k = 0; k < 512 * 256 * 3; ++k) {
    seed = seed * 1664525u + 1013904223u;
    tif.values.push_back((seed >> 24) & 0xFF);
  }
  const std::string input = (dir / "rgb.tif").string();
  testing::WriteTestTiff(input, tif);
  auto src = RasterSource::Open(input);
  ASSERT_TRUE(src->spec().imagery);
  PyramidBuildOptions o;
  o.output = (dir / "out").string();
  o.layout = {64, 1};
  o.max_level = 1;
  o.imagery = true;
  o.encoding = TileEncoding::kPng;
  o.resample.filter = ResampleFilter::kNearest;
  o.input_path = input;
  BuildPyramid(*src, Body(), Mapping(), o);
  auto store = TileStore::Open(o.output);
  EXPECT_TRUE(VerifyPyramid(*store).empty());
  int checked = 0, differs_from_code_mean = 0;
  for (Face f = 0; f < 6; ++f) {
    const auto parent = store->ReadTile(TileKey(f, 0, 0, 0));
    ASSERT_TRUE(parent);
    for (const TileKey& c : TileKey(f, 0, 0, 0).children()) {
      const auto child = store->ReadTile(c);
      ASSERT_TRUE(child);
      const int ox = c.x() * 32, oy = c.y() * 32;
      for (int j = 0; j < 32; j += 5) {
        for (int i = 0; i < 32; i += 5) {
          for (int ch = 0; ch < 3; ++ch) {
            double lin = 0, codes = 0;
            for (int d = 0; d < 4; ++d) {
              const float v = child->at(1 + 2 * i + d % 2, 1 + 2 * j + d / 2, ch);
              lin += SrgbCodeToLinear(v) / 4;
              codes += v / 4.0;
            }
            const double want = 255 * (lin <= 0.0031308 ? lin * 12.92
                                                        : 1.055 * std::pow(lin, 1 / 2.4) - 0.055);
            const float got = parent->at(1 + ox + i, 1 + oy + j, ch);
            EXPECT_NEAR(got, want, 1.5) << f << " " << i << "," << j;
            differs_from_code_mean += std::fabs(got - codes) > 3;
            ++checked;
          }
          EXPECT_EQ(parent->at(1 + ox + i, 1 + oy + j, 3), 255.0f);
        }
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(differs_from_code_mean, checked / 10);
  fs::remove_all(dir);
}

}  // namespace
// int16 interiors are rounded to their stored codes before use
// (RoundToStoredValues), so a resume reads the staged int16 tiles back as
// float32 ones are, and still ends with the uninterrupted build's bytes.
TEST_F(SmallBuild, Int16ResumeReadsStagedTilesToTheSameBytes) {
  auto src = RasterSource::Open(input_);
  PyramidBuildOptions o = Int16Options(4, 0.25);
  o.threads = 2;
  o.output = (dir_ / "whole").string();
  BuildPyramid(*src, Body(), Mapping(MappingMethod::kQsc), o);
  o.output = (dir_ / "cut").string();
  o.progress = [](const BuildProgress& p) {
    if (p.done * 2 >= p.total) throw std::runtime_error("interrupted");
  };
  EXPECT_THROW(BuildPyramid(*src, Body(), Mapping(MappingMethod::kQsc), o), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir_ / "cut"));
  o.progress = {};
  o.resume = true;
  const BuildResult r = BuildPyramid(*src, Body(), Mapping(MappingMethod::kQsc), o);
  EXPECT_GT(r.tiles_skipped, 0u);
  EXPECT_EQ(testing::TreeContents(dir_ / "whole"), testing::TreeContents(dir_ / "cut"));
}

}  // namespace planet
