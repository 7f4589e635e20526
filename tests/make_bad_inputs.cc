// Writes the corpus of broken inputs of tests/data/bad/ (docs/reliability.md)
// into the directory given as the only argument. The files are committed;
// the test bad_inputs.up_to_date checks that this program still writes
// exactly them. Every file is small and made from scratch (no real data),
// by a byte-level TIFF writer (raw_tiff.h) where libtiff would refuse.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "raw_tiff.h"

namespace {

using planet::testing::RawTiff;
using planet::testing::TiffType;

// TIFF and GeoTIFF tags.
constexpr std::uint16_t kImageWidth = 256, kImageLength = 257, kBitsPerSample = 258,
                        kCompression = 259, kPhotometric = 262, kSamplesPerPixel = 277,
                        kRowsPerStrip = 278, kPlanarConfig = 284, kSampleFormat = 339,
                        kPixelScale = 33550, kTiepoint = 33922, kTransformation = 34264,
                        kGeoKeys = 34735, kGdalNodata = 42113;

// GeoKeyDirectory: version 1.1.0, then (key, location 0, count 1, value).
std::vector<std::uint16_t> GeoKeys(std::uint16_t model, std::uint16_t crs_key, std::uint16_t crs) {
  return {1, 1, 0, 3, 1024, 0, 1, model, 1025, 0, 1, 1 /* PixelIsArea */, crs_key, 0, 1, crs};
}
std::vector<std::uint16_t> GeographicKeys() { return GeoKeys(2, 2048, 4326); }  // EPSG:4326

std::vector<std::uint8_t> Floats(const std::vector<float>& v) {
  std::vector<std::uint8_t> b(v.size() * 4);
  if (!v.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

// A w x h float32 grey GeoTIFF (one strip) of `pixels`, covering the globe
// unless `georeference` is false.
RawTiff Float32Tiff(std::uint32_t w, std::uint32_t h, const std::vector<float>& pixels,
                    bool georeference = true) {
  RawTiff t;
  t.Longs(kImageWidth, {w})
      .Longs(kImageLength, {h})
      .Shorts(kBitsPerSample, {32})
      .Shorts(kCompression, {1})
      .Shorts(kPhotometric, {1})
      .Shorts(kSamplesPerPixel, {1})
      .Longs(kRowsPerStrip, {h})
      .Shorts(kPlanarConfig, {1})
      .Shorts(kSampleFormat, {3})
      .Strip(Floats(pixels));
  if (georeference) {
    t.Doubles(kPixelScale, {360.0 / w, 180.0 / h, 0})
        .Doubles(kTiepoint, {0, 0, 0, -180, 90, 0})
        .Shorts(kGeoKeys, GeographicKeys());
  }
  return t;
}

// Smooth made-up terrain, metres.
std::vector<float> Terrain(int w, int h) {
  std::vector<float> v;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) v.push_back(static_cast<float>(1000 * std::sin(x * 0.4) + 50 * y));
  }
  return v;
}

void Write(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_bad_inputs DIR\n");
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  const float kInf = std::numeric_limits<float>::infinity();

  // A good 16 x 8 GeoTIFF cut inside its pixel data.
  {
    const std::vector<std::uint8_t> whole = Float32Tiff(16, 8, Terrain(16, 8)).Bytes();
    Write(dir / "truncated.tif", {whole.begin(), whole.end() - 200});
  }
  // Wrong tag types: ModelPixelScale as ASCII text, ImageWidth as DOUBLE.
  {
    RawTiff t = Float32Tiff(16, 8, Terrain(16, 8), false);
    t.Ascii(kPixelScale, "22.5 22.5 0")
        .Doubles(kTiepoint, {0, 0, 0, -180, 90, 0})
        .Shorts(kGeoKeys, GeographicKeys());
    Write(dir / "wrong_tag_types.tif", t.Bytes());
  }
  // Zero width.
  Write(dir / "zero_width.tif", Float32Tiff(0, 8, {}).Bytes());
  // A header claiming 2^31 x 2^31 pixels (of one tiny strip).
  Write(dir / "huge_2g_x_2g.tif", Float32Tiff(1u << 31, 1u << 31, {1, 2, 3, 4}).Bytes());
  // NaN and +-Inf pixels among valid ones (elevation: they are no data).
  {
    std::vector<float> v = Terrain(16, 8);
    for (int x = 0; x < 16; ++x) v[3 * 16 + x] = x % 3 == 0 ? kNaN : x % 3 == 1 ? kInf : -kInf;
    for (int y = 0; y < 8; ++y) v[y * 16 + 5] = kNaN;
    Write(dir / "nan_inf.tif", Float32Tiff(16, 8, v).Bytes());
  }
  // Every pixel equals the nodata value.
  {
    RawTiff t = Float32Tiff(16, 8, std::vector<float>(16 * 8, -9999.0f));
    t.Ascii(kGdalNodata, "-9999");
    Write(dir / "all_nodata.tif", t.Bytes());
  }
  // A projected CRS: UTM zone 32N (EPSG:32632), metres.
  {
    RawTiff t = Float32Tiff(16, 8, Terrain(16, 8), false);
    t.Doubles(kPixelScale, {1000, 1000, 0})
        .Doubles(kTiepoint, {0, 0, 0, 500000, 5000000, 0})
        .Shorts(kGeoKeys, GeoKeys(1, 3072, 32632));
    Write(dir / "projected.tif", t.Bytes());
  }
  // A rotated transform (ModelTransformation with rotation terms).
  {
    RawTiff t = Float32Tiff(16, 8, Terrain(16, 8), false);
    const double c = std::cos(0.1), s = std::sin(0.1);
    t.Doubles(kTransformation, {22.5 * c, -22.5 * s, 0, -180, 22.5 * s, -22.5 * c, 0, 90,
                                0, 0, 0, 0, 0, 0, 0, 1})
        .Shorts(kGeoKeys, GeographicKeys());
    Write(dir / "rotated.tif", t.Bytes());
  }
  // One pixel covering the whole globe.
  Write(dir / "one_pixel.tif", Float32Tiff(1, 1, {1234.5f}).Bytes());
  // Not an image at all.
  {
    const std::string text = "This is a text file, not a raster.\n";
    Write(dir / "not_an_image.tif", {text.begin(), text.end()});
  }
  // Empty.
  Write(dir / "empty.tif", {});
  // The source of the unreadable file (its mode cannot live in git): a good
  // GeoTIFF that the test copies and makes unreadable.
  Write(dir / "good.tif", Float32Tiff(16, 8, Terrain(16, 8)).Bytes());
  return 0;
}
