// JPEG and PNG inputs decoded row by row (raster_stream.h): the pixels
// OpenImageIO decodes, read in any order and with a cache smaller than the
// image; PNGs of every colour type; interlaced PNGs through OpenImageIO;
// damaged files one clear error.
#include <gtest/gtest.h>
#include <png.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "oiio_module.h"
#include "planet/image_io.h"
#include "planet/raster.h"
#include "raster_block.h"
#include "temp_dir.h"

namespace planet {
namespace {

using testing::TempDirTest;

const std::string kMarble = std::string(PLANET_DATA_DIR) + "/marble_bluemarble.jpg";

// Every sample of `source` as its blocks hold them (8 or 16 bits).
std::vector<std::uint16_t> Samples(const RasterSource& source, std::vector<int> band_order = {}) {
  const RasterSpec& s = source.spec();
  const int b = source.block_size();
  const int bands = (s.height + b - 1) / b;
  if (band_order.empty()) {
    for (int k = 0; k < bands; ++k) band_order.push_back(k);
  }
  std::vector<std::uint16_t> out(static_cast<std::size_t>(s.width) * s.height * s.channels);
  for (const int band : band_order) {
    for (int y = band * b; y < std::min(s.height, band * b + b); ++y) {
      for (int x = 0; x < s.width; ++x) {
        const auto block = source.Block(x, y);
        const unsigned char* p = block->PixelBytes(x, y);
        for (int c = 0; c < s.channels; ++c) {
          std::uint16_t v = p[c];
          if (s.type == SampleType::kUInt16) std::memcpy(&v, p + 2 * c, 2);
          out[(static_cast<std::size_t>(y) * s.width + x) * s.channels + c] = v;
        }
      }
    }
  }
  return out;
}

// The same samples as OpenImageIO decodes them (8-bit files).
std::vector<std::uint16_t> OiioSamples(const std::string& path) {
  detail::OiioImageInfo info;
  std::string why;
  detail::OiioReader* r = detail::Oiio().open(path.c_str(), nullptr, &info, &why);
  EXPECT_NE(r, nullptr) << why;
  if (!r) return {};
  std::vector<unsigned char> bytes(static_cast<std::size_t>(info.width) * info.height * info.channels);
  EXPECT_TRUE(detail::Oiio().read(r, false, 0, info.width, 0, info.height, info.channels,
                                  bytes.data(), &why))
      << why;
  detail::Oiio().close(r);
  return std::vector<std::uint16_t>(bytes.begin(), bytes.end());
}

// Writes a PNG with libpng: `color` a PNG_COLOR_TYPE_*, `depth` bits, rows
// of samples as libpng takes them (16 bits big-endian); palette and tRNS
// optional.
void WritePng(const std::string& path, int w, int h, int color, int depth,
              const std::vector<std::vector<unsigned char>>& rows, bool interlaced = false,
              const std::vector<png_color>& palette = {}, const std::vector<png_byte>& trns = {}) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, w, h, depth, color, interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!palette.empty()) png_set_PLTE(png, info, palette.data(), static_cast<int>(palette.size()));
  if (!trns.empty()) png_set_tRNS(png, info, trns.data(), static_cast<int>(trns.size()), nullptr);
  png_write_info(png, info);
  std::vector<png_bytep> pointers;
  for (const auto& r : rows) pointers.push_back(const_cast<png_bytep>(r.data()));
  png_write_image(png, pointers.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

class RasterStreamTest : public TempDirTest {
 protected:
  static RasterOpenOptions Global(std::size_t cache_bytes = std::size_t(512) << 20) {
    RasterOpenOptions o;
    o.extent = Extent{};
    o.cache_bytes = cache_bytes;
    return o;
  }
  std::string Truncated(const std::string& from, const std::string& name, std::size_t keep) {
    std::ifstream in(from, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    bytes.resize(std::min(keep, bytes.size()));
    std::ofstream(Path(name), std::ios::binary) << bytes;
    return Path(name);
  }
};

// The shipped JPEG decodes to OpenImageIO's pixels, in order, out of order
// (bands passed are skipped, earlier ones decode again from the top) and
// with a cache of a few bands; its format is still "jpeg".
TEST_F(RasterStreamTest, JpegGivesOpenImageIOsPixelsInAnyOrder) {
  const std::vector<std::uint16_t> reference = OiioSamples(kMarble);
  ASSERT_FALSE(reference.empty());
  const auto in_order = RasterSource::Open(kMarble, Global());
  EXPECT_EQ(in_order->spec().format, "jpeg");
  EXPECT_EQ(in_order->spec().channels, 3);
  EXPECT_EQ(Samples(*in_order), reference);
  const auto shuffled = RasterSource::Open(kMarble, Global());
  EXPECT_EQ(Samples(*shuffled, {4, 1, 5, 0, 3, 2}), reference);
  // 2 MiB: about one band of 2700 x 256 RGB blocks at a time.
  const auto small = RasterSource::Open(kMarble, Global(std::size_t(2) << 20));
  EXPECT_EQ(Samples(*small, {5, 0, 2, 1, 4, 3}), reference);
  EXPECT_LE(small->cache_stats().peak_bytes, std::size_t(4) << 20);
}

// PNGs of every colour type: grey, grey+alpha, RGB, RGBA at 8 bits; grey at
// 16 bits (native-endian uint16 samples: elevation); a palette with a tRNS
// chunk (RGBA); grey at 4 bits (8). Interlaced PNGs are read by
// OpenImageIO, with the same pixels (colour not premultiplied by alpha).
TEST_F(RasterStreamTest, PngsOfEveryKindDecodeRowByRow) {
  const int w = 300, h = 520;
  auto pattern = [](int x, int y, int c) { return static_cast<unsigned>((x * 7 + y * 3 + c * 50) % 256); };
  struct Case {
    int color, depth, channels;
  };
  for (const Case c : {Case{PNG_COLOR_TYPE_GRAY, 8, 1}, Case{PNG_COLOR_TYPE_GRAY_ALPHA, 8, 2},
                       Case{PNG_COLOR_TYPE_RGB, 8, 3}, Case{PNG_COLOR_TYPE_RGBA, 8, 4},
                       Case{PNG_COLOR_TYPE_GRAY, 16, 1}}) {
    std::vector<std::vector<unsigned char>> rows(h);
    std::vector<std::uint16_t> expected;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        for (int ch = 0; ch < c.channels; ++ch) {
          const unsigned v = c.depth == 16 ? pattern(x, y, ch) * 251 + x : pattern(x, y, ch);
          expected.push_back(static_cast<std::uint16_t>(v));
          if (c.depth == 16) rows[y].push_back(static_cast<unsigned char>(v >> 8));
          rows[y].push_back(static_cast<unsigned char>(v));
        }
      }
    }
    for (const bool interlaced : {false, true}) {
      const std::string path = Path("p" + std::to_string(c.color) + "_" + std::to_string(c.depth) +
                                    (interlaced ? "i" : "") + ".png");
      WritePng(path, w, h, c.color, c.depth, rows, interlaced);
      RasterOpenOptions o = Global();
      o.imagery = false;
      const auto r = RasterSource::Open(path, o);
      EXPECT_EQ(r->spec().format, "png");
      EXPECT_EQ(r->spec().channels, c.channels);
      EXPECT_EQ(r->spec().type, c.depth == 16 ? SampleType::kUInt16 : SampleType::kUInt8);
      EXPECT_EQ(Samples(*r, {2, 0, 1}), expected) << path;
    }
  }
  // A palette with transparency expands to RGBA; 4-bit grey to 8 bits.
  const std::vector<png_color> palette = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}};
  const std::vector<png_byte> trns = {255, 128};  // entry 2: opaque (not listed)
  std::vector<std::vector<unsigned char>> indexes(4, std::vector<unsigned char>{0, 1, 2, 1});
  WritePng(Path("pal.png"), 4, 4, PNG_COLOR_TYPE_PALETTE, 8, indexes, false, palette, trns);
  const auto pal = RasterSource::Open(Path("pal.png"), Global());
  ASSERT_EQ(pal->spec().channels, 4);
  std::vector<std::uint16_t> rgba;
  for (int y = 0; y < 4; ++y) {
    for (const int i : {0, 1, 2, 1}) {
      rgba.insert(rgba.end(), {palette[i].red, palette[i].green, palette[i].blue,
                               static_cast<std::uint16_t>(i < 2 ? trns[i] : 255)});
    }
  }
  EXPECT_EQ(Samples(*pal), rgba);
  std::vector<std::vector<unsigned char>> nibbles(2, std::vector<unsigned char>{0x0F, 0x8A});
  WritePng(Path("grey4.png"), 4, 2, PNG_COLOR_TYPE_GRAY, 4, nibbles);
  RasterOpenOptions o = Global();
  o.imagery = false;
  const auto g4 = RasterSource::Open(Path("grey4.png"), o);
  EXPECT_EQ(Samples(*g4), (std::vector<std::uint16_t>{0, 255, 136, 170, 0, 255, 136, 170}));
}

// A damaged header is refused at Open; a file cut short is refused where
// its pixels end, naming the file and the row, and not cached (asked
// again, the same error).
TEST_F(RasterStreamTest, DamagedFilesAreOneClearError) {
  const std::string head = Truncated(kMarble, "head.jpg", 60);
  try {
    RasterSource::Open(head, Global());
    FAIL() << "a JPEG cut inside its header was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("'" + head + "': corrupt or truncated JPEG file (", 0), 0u)
        << e.what();
  }
  const std::string half = Truncated(kMarble, "half.jpg", 200000);
  const auto r = RasterSource::Open(half, Global());
  EXPECT_EQ(r->PixelValues(10, 10).size(), 3u);  // the top decodes
  for (int attempt = 0; attempt < 2; ++attempt) {
    try {
      r->PixelValues(10, 1340);
      FAIL() << "the end of a truncated JPEG was read";
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind("'" + half + "': cannot read pixels of row ", 0), 0u) << m;
      EXPECT_NE(m.find("(premature end of JPEG data): the file is corrupt or truncated"),
                std::string::npos)
          << m;
    }
  }
  // A PNG cut short.
  std::vector<std::vector<unsigned char>> rows(1200, std::vector<unsigned char>(900));
  std::mt19937 rng(7);
  for (auto& row : rows) {
    for (auto& v : row) v = static_cast<unsigned char>(rng());
  }
  WritePng(Path("noise.png"), 300, 1200, PNG_COLOR_TYPE_RGB, 8, rows);
  const std::string cut = Truncated(Path("noise.png"), "cut.png", 400000);  // about 440 rows
  const auto p = RasterSource::Open(cut, Global());
  p->PixelValues(0, 0);
  try {
    p->PixelValues(0, 1199);
    FAIL() << "the end of a truncated PNG was read";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("'" + cut + "': cannot read pixels of row ", 0), 0u) << m;
  }
  const std::string png_head = Truncated(Path("noise.png"), "head.png", 20);
  EXPECT_THROW(RasterSource::Open(png_head, Global()), InputError);
}

}  // namespace
}  // namespace planet
