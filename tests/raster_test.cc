#include "planet/raster.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "raster_block.h"
#include "temp_dir.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::TestTiff;
using testing::WriteTestTiff;

class RasterTest : public testing::TempDirTest {
 protected:
  // An 8 x 4 float raster, value = 10 * row + column.
  TestTiff Small() const {
    TestTiff t;
    for (int y = 0; y < t.height; ++y) {
      for (int x = 0; x < t.width; ++x) t.values.push_back(10 * y + x);
    }
    return t;
  }
  // A w x h float raster of the whole longitude range (square pixels of
  // 360 / w degrees), value f(x, y).
  template <typename F>
  static TestTiff Field(int w, int h, F f) {
    TestTiff t;
    t.width = w;
    t.height = h;
    t.lon_step = t.lat_step = 360.0 / w;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) t.values.push_back(f(x, y));
    }
    return t;
  }
  std::string OpenError(const std::string& path, const RasterOpenOptions& o = {}) {
    try {
      RasterSource::Open(path, o);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no error";
  }
};

TEST_F(RasterTest, ReadsTheShippedEtopo5) {
  auto r = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  const RasterSpec& s = r->spec();
  EXPECT_EQ(s.width, 4320);
  EXPECT_EQ(s.height, 2161);
  EXPECT_EQ(s.channels, 1);
  EXPECT_EQ(s.type, SampleType::kInt16);
  EXPECT_EQ(s.geo.crs, "EPSG:4326");
  EXPECT_NEAR(s.geo.west, -180 - 1.0 / 24, 1e-9);
  EXPECT_NEAR(s.geo.north, 90 + 1.0 / 24, 1e-9);
  EXPECT_NEAR(s.geo.lon_step, 1.0 / 12, 1e-12);
  EXPECT_EQ(s.geo.PeriodColumns(s.width), 4320);
  EXPECT_FALSE(s.nodata.has_value());
  EXPECT_FALSE(s.srgb);
  EXPECT_NEAR(s.geo.crs_semi_major, 6378137, 1e-6);
  // The north pole row is ice (about 1400 m in ETOPO5), Everest's cell about 8000 m... the
  // highest value in the file is 7833 m.
  EXPECT_EQ(r->PixelValues(0, 0)[0], r->PixelValues(100, 0)[0]);  // one value all along the pole row
}

TEST_F(RasterTest, ReadsEgm96NodataTag) {
  auto r = RasterSource::Open(PLANET_DATA_DIR "/egm96_15.tif");
  ASSERT_TRUE(r->spec().nodata.has_value());
  EXPECT_NEAR(*r->spec().nodata, -88.8888, 1e-9);
  EXPECT_EQ(r->spec().type, SampleType::kFloat32);
  EXPECT_EQ(r->spec().geo.PeriodColumns(1440), 1440);
}

TEST_F(RasterTest, GlobalImageWithoutGeoreferencingNeedsAnExtent) {
  const std::string jpg = PLANET_DATA_DIR "/marble_bluemarble.jpg";
  EXPECT_EQ(OpenError(jpg), "'" + jpg +
                                "' has no georeferencing: add RasterOpenOptions::extent (W, S, E, N "
                                "degrees; -180, -90, 180, 90 if it covers the whole planet)");
  RasterOpenOptions o;
  o.extent = Extent{};
  auto r = RasterSource::Open(jpg, o);
  EXPECT_EQ(r->spec().channels, 3);
  EXPECT_TRUE(r->spec().srgb);
  EXPECT_EQ(r->spec().geo.crs, "RasterOpenOptions::extent");
  EXPECT_DOUBLE_EQ(r->spec().geo.lon_step, 360.0 / 2700);
  // Decoded to linear light in [0, 1].
  const std::vector<float> p = r->PixelValues(1350, 675);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GE(p[c], 0);
    EXPECT_LE(p[c], 1);
  }
}

TEST_F(RasterTest, PixelIsPointMovesToTheCornerConvention) {
  TestTiff t = Small();
  t.pixel_is_point = true;
  t.west = -180;  // centre of column 0
  t.north = 90;
  WriteTestTiff(Path("p.tif"), t);
  auto r = RasterSource::Open(Path("p.tif"));
  EXPECT_TRUE(r->spec().geo.pixel_is_point);
  EXPECT_DOUBLE_EQ(r->spec().geo.west, -202.5);
  EXPECT_DOUBLE_EQ(r->spec().geo.north, 112.5);
}

TEST_F(RasterTest, ReadsModelTransformationAndScaleOffset) {
  TestTiff t = Small();
  t.transformation = std::vector<double>{45, 0, 0, -180, 0, -45, 0, 90, 0, 0, 0, 0, 0, 0, 0, 1};
  t.gdal_metadata =
      "<GDALMetadata>\n  <Item name=\"OFFSET\" sample=\"0\" role=\"offset\">100</Item>\n"
      "  <Item name=\"SCALE\" sample=\"0\" role=\"scale\">0.5</Item>\n</GDALMetadata>";
  WriteTestTiff(Path("m.tif"), t);
  auto r = RasterSource::Open(Path("m.tif"));
  EXPECT_DOUBLE_EQ(r->spec().geo.lon_step, 45);
  EXPECT_DOUBLE_EQ(r->spec().geo.lat_step, 45);
  EXPECT_DOUBLE_EQ(r->spec().scale, 0.5);
  EXPECT_DOUBLE_EQ(r->spec().offset, 100);
  EXPECT_FLOAT_EQ(r->PixelValues(3, 2)[0], 100 + 0.5 * 23);
}

TEST_F(RasterTest, NodataPixelsBecomeNaN) {
  for (const char* type : {"float32", "int16", "uint8", "uint16", "float64"}) {
    TestTiff t = Small();
    const std::string ty = type;
    t.bits = ty == "float64" ? 64 : ty == "float32" ? 32 : ty == "uint8" ? 8 : 16;
    t.sample_format = ty.rfind("float", 0) == 0 ? SAMPLEFORMAT_IEEEFP
                      : ty == "int16"          ? SAMPLEFORMAT_INT
                                               : SAMPLEFORMAT_UINT;
    t.nodata = "12";
    WriteTestTiff(Path(ty + ".tif"), t);
    auto r = RasterSource::Open(Path(ty + ".tif"));
    EXPECT_STREQ(SampleTypeName(r->spec().type), type);
    EXPECT_TRUE(std::isnan(r->PixelValues(2, 1)[0])) << type;
    EXPECT_EQ(r->PixelValues(3, 1)[0], 13) << type;
  }
}

TEST_F(RasterTest, FloatNodataComparesExactly) {
  TestTiff t = Small();
  t.values[5] = -88.8888;
  t.values[6] = -88.88;  // within 0.01 of nodata: real data
  t.nodata = "-88.8888";
  WriteTestTiff(Path("n.tif"), t);
  auto r = RasterSource::Open(Path("n.tif"));
  EXPECT_TRUE(std::isnan(r->PixelValues(5, 0)[0]));
  EXPECT_FLOAT_EQ(r->PixelValues(6, 0)[0], -88.88f);
}

TEST_F(RasterTest, TiledAndStripedFilesReadTheSame) {
  TestTiff t;
  t.width = 600;
  t.height = 300;
  t.lon_step = t.lat_step = 0.6;
  for (int y = 0; y < t.height; ++y) {
    for (int x = 0; x < t.width; ++x) t.values.push_back(std::sin(x * 0.01) * 1000 + y);
  }
  WriteTestTiff(Path("striped.tif"), t);
  t.tile = 64;
  WriteTestTiff(Path("tiled.tif"), t);
  auto a = RasterSource::Open(Path("striped.tif"));
  auto b = RasterSource::Open(Path("tiled.tif"));
  EXPECT_FALSE(a->spec().tiled);
  EXPECT_TRUE(b->spec().tiled);
  for (int y = 0; y < 300; y += 7) {
    for (int x = 0; x < 600; x += 13) {
      EXPECT_EQ(a->PixelValues(x, y)[0], b->PixelValues(x, y)[0]);
    }
  }
  // A striped file is decoded once per band of rows, not once per block.
  EXPECT_EQ(a->cache_stats().block_reads, 3u * 2u);  // 3 blocks wide, 2 bands
}

// Compressed TIFFs are decoded by libtiff (no OpenImageIO): every codec,
// predictor, strip and tile layout (tiles that are whole blocks, and tiles
// that straddle blocks), byte order and sample type reads the same values
// as the uncompressed file.
TEST_F(RasterTest, CompressedFilesReadAsTheUncompressedOne) {
  struct Case {
    const char* name;
    int bits, format, channels, compression, predictor, tile, tile_height, rows;
    const char* mode;
  };
  const Case cases[] = {
      {"float deflate strips of 7", 32, SAMPLEFORMAT_IEEEFP, 1, COMPRESSION_ADOBE_DEFLATE, PREDICTOR_NONE, 0, 0, 7, "w"},
      {"float deflate fp-predictor tiles 64", 32, SAMPLEFORMAT_IEEEFP, 1, COMPRESSION_ADOBE_DEFLATE,
       PREDICTOR_FLOATINGPOINT, 64, 0, 0, "w"},
      {"float lzw tiles 48x80, big-endian", 32, SAMPLEFORMAT_IEEEFP, 1, COMPRESSION_LZW, PREDICTOR_NONE, 48,
       80, 0, "wb"},
      {"int16 zstd predictor strips of 300", 16, SAMPLEFORMAT_INT, 1, COMPRESSION_ZSTD,
       PREDICTOR_HORIZONTAL, 0, 0, 300, "w"},
      {"uint16 packbits tiles 256, big-endian", 16, SAMPLEFORMAT_UINT, 1, COMPRESSION_PACKBITS,
       PREDICTOR_NONE, 256, 0, 0, "wb"},
      {"rgb deflate predictor strips of 16", 8, SAMPLEFORMAT_UINT, 3, COMPRESSION_ADOBE_DEFLATE,
       PREDICTOR_HORIZONTAL, 0, 0, 16, "w"},
      {"grey+alpha lzma tiles 32x16", 8, SAMPLEFORMAT_UINT, 2, COMPRESSION_LZMA, PREDICTOR_NONE, 32, 16, 0, "w"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    TestTiff t;
    t.width = 600;
    t.height = 300;
    t.lon_step = t.lat_step = 0.6;
    t.bits = c.bits;
    t.sample_format = c.format;
    t.channels = c.channels;
    for (int y = 0; y < t.height; ++y) {
      for (int x = 0; x < t.width; ++x) {
        for (int ch = 0; ch < c.channels; ++ch) {
          const double v = std::sin(x * 0.01 + ch) * 1000 + y;  // -1000..1299
          t.values.push_back(c.bits == 8                       ? std::fmod(std::fabs(v), 256.0)
                             : c.format == SAMPLEFORMAT_UINT ? v + 1000  // unsigned: 0..2299
                                                             : v);
        }
      }
    }
    t.rows_per_strip = 300;
    WriteTestTiff(Path("plain.tif"), t);
    t.compression = c.compression;
    t.predictor = c.predictor;
    t.tile = c.tile;
    t.tile_height = c.tile_height;
    t.rows_per_strip = c.rows;
    t.mode = c.mode;
    WriteTestTiff(Path("packed.tif"), t);
    auto a = RasterSource::Open(Path("plain.tif"));
    auto b = RasterSource::Open(Path("packed.tif"));
    EXPECT_EQ(b->spec().width, 600);
    EXPECT_EQ(b->spec().channels, c.channels);
    EXPECT_EQ(b->spec().type, a->spec().type);
    std::size_t compared = 0;
    for (int y = 0; y < 300; y += 3) {
      for (int x = 0; x < 600; x += 5) {
        ASSERT_EQ(a->PixelValues(x, y), b->PixelValues(x, y)) << x << ", " << y;
        ++compared;
      }
    }
    // The last row and column (the edges of partial tiles and strips).
    for (int x = 0; x < 600; ++x) ASSERT_EQ(a->PixelValues(x, 299), b->PixelValues(x, 299)) << x;
    for (int y = 0; y < 300; ++y) ASSERT_EQ(a->PixelValues(599, y), b->PixelValues(599, y)) << y;
    EXPECT_EQ(compared, 100u * 120u);
  }
}

// Many threads read the blocks of one compressed file at once: each block
// is decoded once and holds the file's values.
TEST_F(RasterTest, CompressedBlocksDecodeOnceUnderManyReaders) {
  TestTiff t = Field(1536, 512, [](int x, int y) { return x + 1536.0 * y; });
  t.tile = 256;
  t.compression = COMPRESSION_ADOBE_DEFLATE;
  WriteTestTiff(Path("z.tif"), t);
  auto r = RasterSource::Open(Path("z.tif"));
  std::vector<std::thread> threads;
  std::atomic<int> wrong{0};
  for (int k = 0; k < 6; ++k) {
    threads.emplace_back([&, k] {
      for (int pass = 0; pass < 3; ++pass) {
        for (int i = 0; i < 12; ++i) {
          const int block = (i + k * 5) % 12;  // threads start at different blocks
          const int x = (block % 6) * 256 + 17 * k, y = (block / 6) * 256 + 31 * pass;
          if (r->PixelValues(x, y)[0] != static_cast<float>(x + 1536.0 * y)) ++wrong;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(r->cache_stats().block_reads, 12u);
}

// A compressed file whose data is damaged: one clear error naming the file
// and the rows, when its pixels are read.
TEST_F(RasterTest, DamagedCompressedDataIsOneClearError) {
  TestTiff t = Field(512, 256, [](int x, int y) { return std::sin(x * 0.05) * std::cos(y * 0.03) * 500; });
  t.tile = 256;
  t.compression = COMPRESSION_ADOBE_DEFLATE;
  WriteTestTiff(Path("z.tif"), t);
  // Garble the second tile's compressed bytes (the file keeps its size).
  std::uint64_t offset = 0, count = 0;
  {
    TIFF* tif = TIFFOpen(Path("z.tif").c_str(), "r");
    ASSERT_NE(tif, nullptr);
    std::uint64_t* offsets = nullptr;
    std::uint64_t* counts = nullptr;
    ASSERT_TRUE(TIFFGetField(tif, TIFFTAG_TILEOFFSETS, &offsets));
    ASSERT_TRUE(TIFFGetField(tif, TIFFTAG_TILEBYTECOUNTS, &counts));
    offset = offsets[1];
    count = counts[1];
    TIFFClose(tif);
  }
  {
    std::fstream f(Path("z.tif"), std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(static_cast<std::streamoff>(offset + 2));
    const std::string junk(static_cast<std::size_t>(count - 4), '\xff');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  auto r = RasterSource::Open(Path("z.tif"));
  EXPECT_FLOAT_EQ(r->PixelValues(10, 10)[0], static_cast<float>(t.values[10 * 512 + 10]));
  try {
    r->PixelValues(300, 10);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "'" + Path("z.tif") + "': cannot read pixels of rows 0..255 (" +
                                         "tile 1: ZIPDecode: Decoding error at scanline 256): " +
                                         "the file is corrupt or truncated");
  }
}

TEST_F(RasterTest, CacheStaysWithinItsBudget) {
  TestTiff t;
  t.width = 1024;
  t.height = 512;
  t.lon_step = t.lat_step = 360.0 / 1024;
  t.tile = 256;
  t.values.assign(static_cast<std::size_t>(t.width) * t.height, 1.0);
  WriteTestTiff(Path("big.tif"), t);
  RasterOpenOptions o;
  o.cache_bytes = 3 * 256 * 256 * 4;  // three blocks of float32
  auto r = RasterSource::Open(Path("big.tif"), o);
  for (int y = 0; y < 512; y += 256) {
    for (int x = 0; x < 1024; x += 256) r->Block(x, y);
  }
  EXPECT_EQ(r->cache_stats().block_reads, 8u);
  EXPECT_LE(r->cache_stats().peak_bytes, o.cache_bytes);
}

TEST_F(RasterTest, RefusesBadInputWithOneClearMessage) {
  const std::string missing = Path("missing.tif");
  EXPECT_EQ(OpenError(missing), "cannot open '" + missing + "': No such file or directory");
  EXPECT_EQ(OpenError(dir_.string()), "cannot open '" + dir_.string() + "': it is a directory");
  std::ofstream(Path("empty.tif")).close();
  EXPECT_EQ(OpenError(Path("empty.tif")), "'" + Path("empty.tif") + "': empty file, not an image");
  std::ofstream(Path("text.tif")) << "this is not an image\n";
  EXPECT_EQ(OpenError(Path("text.tif")).rfind("'" + Path("text.tif") + "': not an image that can be read (", 0), 0u)
      << OpenError(Path("text.tif"));

  TestTiff projected = Small();
  projected.model = ModelTypeProjected;
  projected.projected_code = 32632;
  WriteTestTiff(Path("utm.tif"), projected);
  EXPECT_EQ(OpenError(Path("utm.tif")),
            "'" + Path("utm.tif") +
                "': projected CRS EPSG:32632 is not supported: libplanet reads latitude/longitude "
                "(geographic) rasters; reproject it to EPSG:4326 first (e.g. gdalwarp -t_srs EPSG:4326)");

  TestTiff rotated = Small();
  rotated.transformation = std::vector<double>{45, 1, 0, -180, 0.5, -45, 0, 90, 0, 0, 0, 0, 0, 0, 0, 1};
  WriteTestTiff(Path("rot.tif"), rotated);
  EXPECT_EQ(OpenError(Path("rot.tif")),
            "'" + Path("rot.tif") +
                "': rotated or sheared ModelTransformation (terms 1.000000, 0.500000) is not "
                "supported: libplanet reads north-up latitude/longitude grids");

  TestTiff plain = Small();
  plain.georeferenced = false;
  WriteTestTiff(Path("plain.tif"), plain);
  EXPECT_EQ(OpenError(Path("plain.tif")),
            "'" + Path("plain.tif") +
                "' has no georeferencing: add RasterOpenOptions::extent (W, S, E, N degrees; "
                "-180, -90, 180, 90 if it covers the whole planet)");

  TestTiff int32 = Small();
  int32.sample_format = SAMPLEFORMAT_INT;
  WriteTestTiff(Path("int32.tif"), int32);
  EXPECT_EQ(OpenError(Path("int32.tif")),
            "'" + Path("int32.tif") +
                "': sample type int is not supported (supported: uint8, uint16, int16, float32, "
                "float64)");

  // Truncated: the first half of a real GeoTIFF (its directory is at the
  // start, so its tiles are cut off), and the first 100 bytes (no directory).
  {
    std::ifstream in(PLANET_DATA_DIR "/etopo5.tif", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(Path("half.tif"), std::ios::binary).write(bytes.data(), 3858355);
    std::ofstream(Path("head.tif"), std::ios::binary).write(bytes.data(), 100);
  }
  EXPECT_EQ(OpenError(Path("half.tif")),
            "'" + Path("half.tif") +
                "': truncated file: tile 69 ends at byte 3868764 but the file has 3858355 bytes");
  EXPECT_EQ(OpenError(Path("head.tif")),
            "'" + Path("head.tif") +
                "': corrupt or truncated TIFF file: its directory cannot be read");
}

// The TIFF directory scan (tag types, image size) reads every layout of
// the file: little- and big-endian, classic and BigTIFF.
TEST_F(RasterTest, ReadsBigEndianAndBigTiffFilesAlike) {
  for (const char* mode : {"w", "wb", "w8", "wb8"}) {
    TestTiff t = Small();
    t.mode = mode;
    WriteTestTiff(Path("t.tif"), t);
    auto r = RasterSource::Open(Path("t.tif"));
    EXPECT_EQ(r->spec().width, 8) << mode;
    EXPECT_EQ(r->spec().height, 4) << mode;
    EXPECT_DOUBLE_EQ(r->spec().geo.lon_step, 45) << mode;
    EXPECT_EQ(r->PixelValues(3, 2)[0], 23) << mode;
  }
}

// A raster whose pixels a function gives: read block by block (256 pixels
// a side, each once while cached), decoded as a file of its spec would be;
// a spec it cannot hold is refused with the reason; a reader's error
// reaches the caller and leaves nothing cached.
TEST(RasterFromReader, ReadsBlocksThroughTheFunction) {
  RasterSpec spec;
  spec.path = "pattern";
  spec.width = 600;
  spec.height = 300;
  spec.channels = 1;
  spec.type = SampleType::kInt16;
  spec.nodata = -1;
  spec.scale = 0.5;
  spec.geo.west = -180;
  spec.geo.north = 90;
  spec.geo.lon_step = spec.geo.lat_step = 0.6;
  std::atomic<int> calls{0};
  std::atomic<bool> fail{false};
  auto read = [&](int x0, int y0, int w, int h, unsigned char* out, std::size_t row_bytes) {
    ++calls;
    if (fail) throw InputError("'pattern': the reader failed");
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const int x = x0 + i, y = y0 + j;
        const std::int16_t v = static_cast<std::int16_t>(x == y ? -1 : x + 2 * y);
        std::memcpy(out + j * row_bytes + 2 * i, &v, 2);
      }
    }
  };
  const auto r = RasterSource::FromReader(spec, read, std::size_t(64) << 20);
  EXPECT_EQ(r->block_size(), 256);
  EXPECT_EQ(r->PixelValues(10, 20)[0], 0.5f * 50);
  EXPECT_EQ(r->PixelValues(599, 299)[0], 0.5f * (599 + 598));
  EXPECT_TRUE(std::isnan(r->PixelValues(7, 7)[0]));  // nodata
  EXPECT_EQ(calls.load(), 2);                        // blocks (0, 0) and (2, 1)
  r->PixelValues(11, 21);
  EXPECT_EQ(calls.load(), 2);
  fail = true;
  EXPECT_THROW(r->PixelValues(300, 0), InputError);
  EXPECT_THROW(r->PixelValues(300, 0), InputError);  // not cached: read again
  EXPECT_EQ(calls.load(), 4);
  auto refused = [&](RasterSpec s) {
    try {
      RasterSource::FromReader(s, read, 1 << 20);
      return std::string("accepted");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
  };
  RasterSpec bad = spec;
  bad.width = 0;
  EXPECT_EQ(refused(bad), "RasterSource::FromReader ('pattern'): size 0 x 300 (each side must be 1..2^30)");
  bad = spec;
  bad.channels = 5;
  EXPECT_EQ(refused(bad), "RasterSource::FromReader ('pattern'): 5 channels (1..4)");
  bad = spec;
  bad.type = SampleType::kFloat64;
  EXPECT_EQ(refused(bad), "RasterSource::FromReader ('pattern'): float64 samples (give float32)");
  bad = spec;
  bad.imagery = true;
  EXPECT_EQ(refused(bad), "RasterSource::FromReader ('pattern'): imagery must be uint8 or float32");
  bad = spec;
  bad.geo.lat_step = 0;
  EXPECT_EQ(refused(bad),
            "RasterSource::FromReader ('pattern'): steps must be positive and finite, the origin finite");
}

TEST(Extent, ParsesAndValidates) {
  const Extent e = Extent::Parse("-10,20.5,30,40");
  EXPECT_EQ(e.west, -10);
  EXPECT_EQ(e.south, 20.5);
  auto error = [](const std::string& s) -> std::string {
    try {
      Extent::Parse(s);
    } catch (const std::invalid_argument& err) {
      return err.what();
    }
    return "no error";
  };
  EXPECT_EQ(error("1,2,3"), "extent '1,2,3' is not four numbers W,S,E,N");
  EXPECT_EQ(error("1,2,x,4"), "extent '1,2,x,4': 'x' is not a finite number");
  EXPECT_EQ(error("0,50,10,40"), "extent '0,50,10,40': latitudes must satisfy -90 <= south < north <= 90");
  EXPECT_EQ(error("10,0,0,10"), "extent '10,0,0,10': longitudes must satisfy west < east <= west + 360");
  EXPECT_EQ(error("-180,-90,181,90"), "extent '-180,-90,181,90': longitudes must satisfy west < east <= west + 360");
}

}  // namespace
}  // namespace planet
