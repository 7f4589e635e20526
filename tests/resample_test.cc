#include "planet/resample.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <random>

#include "planet/image_io.h"
#include "planet/tile.h"
#include "temp_dir.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::TestTiff;
using testing::WriteTestTiff;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

// A smooth field on the sphere: a polynomial in the direction, so smooth in
// 3-D, with no special behaviour at the poles or the antimeridian.
double Field(double lat, double lon) {
  const double x = std::cos(lat * kDeg) * std::cos(lon * kDeg);
  const double y = std::cos(lat * kDeg) * std::sin(lon * kDeg);
  const double z = std::sin(lat * kDeg);
  return 1000 * (x * x - y * z) + 500 * z + 300 * x * y;
}

class ResampleTest : public testing::TempDirTest {
 protected:
  // The field sampled at pixel centres of a global w x h float raster.
  std::string FieldRaster(int w, int h) {
    TestTiff t;
    t.width = w;
    t.height = h;
    t.lon_step = 360.0 / w;
    t.lat_step = 180.0 / h;
    t.rows_per_strip = 16;
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        t.values.push_back(Field(90 - (j + 0.5) * t.lat_step, -180 + (i + 0.5) * t.lon_step));
      }
    }
    const std::string path = Path("field.tif");
    WriteTestTiff(path, t);
    return path;
  }
};

// The lat/lon of output pixel (i, j) of `grid`, through the library's chain.
LatLon PixelLatLon(const Body& body, const Mapping& m, const FaceGrid& g, int i, int j) {
  const FaceUV<double> f =
      UnfoldAdjusted(g.face, SToU(g.s0 + (i + 0.5) * g.step), TToV(g.t0 + (j + 0.5) * g.step));
  const UV<double> uv = m.Inverse(f.u, f.v);
  return body.DirectionToGeodetic(FaceUVToDirection(f.face, uv.u, uv.v));
}

// Bilinear interpolation on a grid of spacing h (radians) errs by at most
// (h_lon^2 max|f_lon lon| + h_lat^2 max|f_lat lat|) / 8, plus the gradient
// times the coordinate interpolation error (0.01 pixel on each axis). The second
// derivatives are bounded here numerically over the sphere.
TEST_F(ResampleTest, MatchesAnAnalyticFieldWithinTheInterpolationBound) {
  const int w = 720, h = 360;
  auto source = RasterSource::Open(FieldRaster(w, h));
  double f_ll = 0, f_pp = 0, grad = 0;
  const double e = 1e-3;
  for (double lat = -89.5; lat <= 89.5; lat += 0.5) {
    for (double lon = -180; lon < 180; lon += 0.5) {
      const double c = Field(lat, lon);
      f_ll = std::max(f_ll, std::fabs(Field(lat, lon + e) - 2 * c + Field(lat, lon - e)) / (e * e));
      f_pp = std::max(f_pp, std::fabs(Field(lat + e, lon) - 2 * c + Field(lat - e, lon)) / (e * e));
      grad = std::max(grad, (std::fabs(Field(lat, lon + e) - c) + std::fabs(Field(lat + e, lon) - c)) / e);
    }
  }
  const double step = 0.5;  // degrees per input pixel, both axes
  const double bound = (step * step * (f_ll + f_pp)) / 8 + grad * step * 0.01 + 1e-3;
  const Body sphere = Body::Sphere();
  for (const auto& info : AllMappingMethods()) {
    const Mapping m(info.method);
    for (Face face = 0; face < kFaceCount; ++face) {
      const FaceGrid grid = FaceGrid::WholeFace(face, 256);
      const std::vector<float> out = Resample(*source, sphere, m, grid);
      double worst = 0;
      for (int j = 0; j < grid.height; ++j) {
        for (int i = 0; i < grid.width; ++i) {
          const LatLon ll = PixelLatLon(sphere, m, grid, i, j);
          if (std::fabs(ll.lat) > 89) continue;  // pixels averaged over the pole region
          const double v = out[static_cast<std::size_t>(j) * grid.width + i];
          worst = std::max(worst, std::fabs(v - Field(ll.lat, ll.lon)));
        }
      }
      EXPECT_LE(worst, bound) << info.name << " face " << face;
    }
  }
}

TEST_F(ResampleTest, NearestMatchesTheInputPixelOnRealData) {
  auto source = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  const RasterSpec& spec = source->spec();
  const Body wgs84;
  const Mapping m(MappingMethod::kAlgebraic);
  ResampleOptions o;
  o.filter = ResampleFilter::kNearest;
  std::mt19937 rng(7);
  for (Face face = 0; face < kFaceCount; ++face) {
    const FaceGrid grid = FaceGrid::WholeFace(face, 2048);  // finer than the input: no averaging
    const std::vector<float> out = Resample(*source, wgs84, m, grid, o);
    for (int n = 0; n < 300; ++n) {
      const int i = static_cast<int>(rng() % 2048), j = static_cast<int>(rng() % 2048);
      const LatLon ll = PixelLatLon(wgs84, m, grid, i, j);
      if (std::fabs(ll.lat) > 60) continue;  // averaged in longitude further north and south
      double d = ll.lon - spec.geo.west;
      d -= 360 * std::floor(d / 360);
      const int x = static_cast<int>(d / spec.geo.lon_step);
      const int y = static_cast<int>((spec.geo.north - ll.lat) / spec.geo.lat_step);
      const float expected = source->PixelValues(x, y)[0];
      // The coordinate interpolation (0.01 pixel) may move a sample next to
      // a pixel edge into the neighbour.
      const double fx = d / spec.geo.lon_step - x, fy = (spec.geo.north - ll.lat) / spec.geo.lat_step - y;
      if (fx < 0.02 || fx > 0.98 || fy < 0.02 || fy > 0.98) continue;
      EXPECT_EQ(out[static_cast<std::size_t>(j) * 2048 + i], expected)
          << "face " << face << " pixel " << i << "," << j << " lat " << ll.lat << " lon " << ll.lon;
    }
  }
}

TEST_F(ResampleTest, PolesTakeThePoleRows) {
  // ETOPO5's first and last rows are the poles themselves. At 2048 pixels a
  // face, the pixels around a polar face's centre lie within 0.05 degrees of
  // the pole: their values come from the two rows nearest the pole.
  auto source = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  const int h = source->spec().height, w = source->spec().width;
  auto range = [&](int row0, int row1) {
    float lo = 1e9f, hi = -1e9f;
    for (int y = row0; y <= row1; ++y) {
      for (int x = 0; x < w; ++x) {
        const float v = source->PixelValues(x, y)[0];
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
    return std::pair{lo, hi};
  };
  const auto north = range(0, 1), south = range(h - 2, h - 1);
  const Body wgs84;
  const int n = 2048;
  for (const Mapping& m : {Mapping(MappingMethod::kQsc), Mapping(MappingMethod::kGnomonic)}) {
    for (Face face : {4, 5}) {
      // Just the 4 x 4 pixels around the face centre.
      const FaceGrid grid{face, 0.5 - 2.0 / n, 0.5 - 2.0 / n, 1.0 / n, 4, 4};
      const std::vector<float> out = Resample(*source, wgs84, m, grid);
      const auto [lo, hi] = face == 4 ? north : south;
      for (float v : out) {
        EXPECT_GE(v, lo) << m.ToString() << " face " << face;
        EXPECT_LE(v, hi) << m.ToString() << " face " << face;
      }
    }
  }
}

// Near a pole an output pixel covers many input columns (its footprint is
// a long thin parallelogram along the parallels, sheared where the face's
// axes run diagonally to them): its box-filter mean of stripes one input
// column wide, alternating 0 and 100, is their mean (4.5 at most from it
// here, sheared or not); a sampling that skipped columns (fewer samples
// along the footprint than input columns under it) would alias them into
// 0 or 100. (Sampling sheared footprints along their diagonals instead, with
// as many samples as the diagonals' lengths, took 22 where the cap on
// samples per axis cut the long diagonal's.)
TEST_F(ResampleTest, FootprintsNearThePoleAverageStripesOfSingleColumns) {
  TestTiff t;
  t.width = 1800;
  t.height = 900;
  t.bits = 8;
  t.sample_format = SAMPLEFORMAT_UINT;
  t.lon_step = t.lat_step = 0.2;
  t.rows_per_strip = 64;
  for (int j = 0; j < t.height; ++j) {
    for (int i = 0; i < t.width; ++i) t.values.push_back(i % 2 ? 100 : 0);
  }
  WriteTestTiff(Path("stripes.tif"), t);
  auto source = RasterSource::Open(Path("stripes.tif"));
  const Body sphere = Body::Sphere();
  const Mapping m(MappingMethod::kQsc);
  const int n = 128;  // 0.7 degrees a pixel: 3.5 input rows, 3.5 / cos(lat) columns
  for (Face face : {4, 5}) {
    const FaceGrid grid = FaceGrid::WholeFace(face, n);
    const std::vector<float> out = Resample(*source, sphere, m, grid);
    double worst_diagonal = 0, worst_axis = 0;
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const LatLon ll = PixelLatLon(sphere, m, grid, i, j);
        if (std::fabs(ll.lat) < 70 || std::fabs(ll.lat) > 89) continue;
        const double d = std::fabs(out[j * n + i] - 50.0);
        // Near the face's diagonals the footprints are sheared most.
        const double s = (i + 0.5) / n - 0.5, tt = (j + 0.5) / n - 0.5;
        double& worst = std::fabs(std::fabs(s) - std::fabs(tt)) < 0.1 ? worst_diagonal : worst_axis;
        worst = std::max(worst, d);
      }
    }
    EXPECT_LT(worst_diagonal, 12) << "face " << face;
    EXPECT_LT(worst_axis, 12) << "face " << face;
  }
}

TEST_F(ResampleTest, NodataNeverBleedsAndCoverageFollowsInputPixels) {
  // A constant field with a nodata hole and a NaN pixel: every valid output
  // value is exactly the constant; output inside the hole is NaN.
  TestTiff t;
  t.width = 360;
  t.height = 180;
  t.lon_step = t.lat_step = 1;
  t.nodata = "-9999";
  t.values.assign(360 * 180, 42.0);
  for (int j = 80; j < 100; ++j) {
    for (int i = 170; i < 200; ++i) t.values[j * 360 + i] = -9999;  // lat 10..-10, lon -10..20
  }
  t.values[45 * 360 + 45] = std::nan("");
  WriteTestTiff(Path("hole.tif"), t);
  auto source = RasterSource::Open(Path("hole.tif"));
  const Body sphere = Body::Sphere();
  const Mapping m(MappingMethod::kTanh);
  for (ResampleFilter f : {ResampleFilter::kNearest, ResampleFilter::kBilinear, ResampleFilter::kBicubic}) {
    ResampleOptions o;
    o.filter = f;
    const FaceGrid grid = FaceGrid::WholeFace(0, 200);
    const std::vector<float> out = Resample(*source, sphere, m, grid, o);
    int holes = 0;
    for (int j = 0; j < 200; ++j) {
      for (int i = 0; i < 200; ++i) {
        const float v = out[j * 200 + i];
        const LatLon ll = PixelLatLon(sphere, m, grid, i, j);
        const bool inside = ll.lat < 10 - 0.02 && ll.lat > -10 + 0.02 && ll.lon > -10 + 0.02 && ll.lon < 20 - 0.02;
        const bool outside = ll.lat > 10 + 0.5 || ll.lat < -10 - 0.5 || ll.lon < -10 - 0.5 || ll.lon > 20 + 0.5;
        if (std::isnan(v)) {
          ++holes;
          EXPECT_FALSE(outside) << ResampleFilterName(f) << " " << ll.lat << "," << ll.lon;
          continue;
        }
        {
          EXPECT_EQ(v, 42.0f) << ResampleFilterName(f);
          EXPECT_FALSE(inside) << ResampleFilterName(f) << " " << ll.lat << "," << ll.lon;
        }
      }
    }
    EXPECT_GT(holes, 1000);
  }
}

TEST_F(ResampleTest, RegionalRasterAcrossTheAntimeridian) {
  // Longitudes 170..190 (that is 170..-170), latitudes 10..-10.
  TestTiff t;
  t.width = 40;
  t.height = 40;
  t.west = 170;
  t.north = 10;
  t.lon_step = t.lat_step = 0.5;
  t.values.assign(40 * 40, 7.0);
  WriteTestTiff(Path("am.tif"), t);
  auto source = RasterSource::Open(Path("am.tif"));
  EXPECT_EQ(source->spec().geo.PeriodColumns(40), 0);
  const Body sphere = Body::Sphere();
  const Mapping m;
  const FaceGrid grid = FaceGrid::WholeFace(1, 180);  // centred on lon 180
  const std::vector<float> out = Resample(*source, sphere, m, grid);
  int covered = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 180; ++i) {
      const LatLon ll = PixelLatLon(sphere, m, grid, i, j);
      const double dl = std::fabs(ll.lon) - 170;  // >= 0 inside the band of longitudes
      const bool inside = dl > 0.02 && std::fabs(ll.lat) < 10 - 0.02;
      const bool outside = dl < -0.02 || std::fabs(ll.lat) > 10 + 0.02;
      const float v = out[j * 180 + i];
      if (inside) {
        EXPECT_EQ(v, 7.0f) << ll.lat << "," << ll.lon;
        ++covered;
      }
      if (outside) {
        EXPECT_TRUE(std::isnan(v)) << ll.lat << "," << ll.lon;
      }
    }
  }
  EXPECT_GT(covered, 1000);
}

TEST_F(ResampleTest, LongitudesFrom0To360ReadTheSame) {
  // The same field stored with columns starting at lon 0 and at lon -180.
  TestTiff a, b;
  for (TestTiff* t : {&a, &b}) {
    t->width = 360;
    t->height = 180;
    t->lon_step = t->lat_step = 1;
  }
  b.west = 0;
  for (int j = 0; j < 180; ++j) {
    for (int i = 0; i < 360; ++i) {
      a.values.push_back(Field(89.5 - j, -179.5 + i));
      b.values.push_back(Field(89.5 - j, 0.5 + i));
    }
  }
  WriteTestTiff(Path("a.tif"), a);
  WriteTestTiff(Path("b.tif"), b);
  auto sa = RasterSource::Open(Path("a.tif"));
  auto sb = RasterSource::Open(Path("b.tif"));
  const Body sphere = Body::Sphere();
  for (Face face = 0; face < kFaceCount; ++face) {
    const std::vector<float> oa = Resample(*sa, sphere, Mapping(), FaceGrid::WholeFace(face, 64));
    const std::vector<float> ob = Resample(*sb, sphere, Mapping(), FaceGrid::WholeFace(face, 64));
    for (std::size_t k = 0; k < oa.size(); ++k) ASSERT_NEAR(oa[k], ob[k], 1e-2) << face << " " << k;
  }
}

TEST_F(ResampleTest, SameBytesWithAnyThreadCount) {
  auto source = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  const Body wgs84;
  const Mapping m(MappingMethod::kQsc);
  for (Face face : {0, 4}) {
    ResampleOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const FaceGrid grid = FaceGrid::WholeFace(face, 300);
    const std::vector<float> a = Resample(*source, wgs84, m, grid, one);
    const std::vector<float> b = Resample(*source, wgs84, m, grid, two);
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
  }
}

TEST_F(ResampleTest, ImageryIsAveragedInLinearLight) {
  // Alternating black and white pixels, averaged over many: linear 0.5 is
  // sRGB 188, not 128.
  TestTiff t;
  t.width = 720;
  t.height = 360;
  t.channels = 3;
  t.bits = 8;
  t.sample_format = SAMPLEFORMAT_UINT;
  t.lon_step = t.lat_step = 0.5;
  for (int j = 0; j < 360; ++j) {
    for (int i = 0; i < 720; ++i) {
      for (int c = 0; c < 3; ++c) t.values.push_back(((i + j) % 2) ? 255 : 0);
    }
  }
  WriteTestTiff(Path("checker.tif"), t);
  auto source = RasterSource::Open(Path("checker.tif"));
  EXPECT_TRUE(source->spec().srgb);
  const std::vector<float> out =
      Resample(*source, Body::Sphere(), Mapping(), FaceGrid::WholeFace(0, 16));
  const std::vector<std::uint8_t> rgba = EncodeRgba8(out, 3, true);
  for (int k = 5 * 16 + 5; k < 5 * 16 + 10; ++k) {
    EXPECT_NEAR(rgba[4 * k], 188, 3);
    EXPECT_EQ(rgba[4 * k + 3], 255);
  }
}

TEST_F(ResampleTest, BordersAcrossFaceEdgesRepeatTheNeighbourFace) {
  auto source = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  const Body wgs84;
  const Mapping m(MappingMethod::kAlgebraic);
  const int n = 128, border = 2;
  // Face 0 with a border: its left border lies on face 3 (face 3's u' = +1
  // edge meets face 0's u' = -1 edge), its top border on face 4.
  FaceGrid g0{0, -border / double(n), -border / double(n), 1.0 / n, n + 2 * border, n + 2 * border};
  ResampleOptions exact;  // the two grids interpolate coordinates differently otherwise
  exact.max_coordinate_error = 0;
  const std::vector<float> a = Resample(*source, wgs84, m, g0, exact);
  const std::vector<float> f3 = Resample(*source, wgs84, m, FaceGrid::WholeFace(3, n), exact);
  const std::vector<float> f4 = Resample(*source, wgs84, m, FaceGrid::WholeFace(4, n), exact);
  const int w = n + 2 * border;
  for (int j = 0; j < n; ++j) {
    for (int b = 0; b < border; ++b) {
      // Left border column b is face 3's column n - border + b, same row.
      EXPECT_NEAR(a[(j + border) * w + b], f3[j * n + (n - border + b)], 1e-3) << j << " " << b;
      // Top border row b is face 4's row n - border + b, same column.
      EXPECT_NEAR(a[b * w + j + border], f4[(n - border + b) * n + j], 1e-3) << j << " " << b;
    }
  }
}

TEST(LinearToSrgb8, RoundsInSrgbSpace) {
  for (int code = 0; code < 256; ++code) {
    const double c = code / 255.0;
    const double linear = c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
    EXPECT_EQ(LinearToSrgb8(static_cast<float>(linear)), code);
  }
  EXPECT_EQ(LinearToSrgb8(-1), 0);
  EXPECT_EQ(LinearToSrgb8(2), 255);
  EXPECT_EQ(LinearToSrgb8(std::nanf("")), 0);
}

// EncodeRgb8 writes EncodeRgba8's colour bytes without alpha (no data:
// black), for grey and RGB; alpha channels are refused.
TEST(EncodeRgb8, IsEncodeRgba8WithoutAlpha) {
  for (const bool srgb : {false, true}) {
    const std::vector<float> rgb{0.3f, 0.0f, 1.5f, std::nanf(""), 0.2f, 0.4f, 0.01f, 0.5f, 0.99f, -1, 0.7f, 0.25f};
    for (const int channels : {1, 3}) {
      const std::vector<std::uint8_t> rgba = EncodeRgba8(rgb, channels, srgb);
      std::vector<std::uint8_t> out(rgb.size() / channels * 3);
      EncodeRgb8(rgb, channels, srgb, out.data());
      for (std::size_t i = 0; i < out.size() / 3; ++i) {
        for (int c = 0; c < 3; ++c) EXPECT_EQ(out[i * 3 + c], rgba[i * 4 + c]) << i << " " << c;
      }
    }
  }
  std::vector<std::uint8_t> out(12);
  EXPECT_THROW(EncodeRgb8(std::vector<float>(8, 0.5f), 4, true, out.data()), std::invalid_argument);
}

// Each 8-bit code's value encodes back to that code (sRGB and linear), and
// rounding imagery to codes is idempotent and keeps no data.
TEST(Rgba8CodeValue, EncodesBackToItsCode) {
  for (const bool srgb : {false, true}) {
    std::vector<float> grey;
    for (int code = 0; code < 256; ++code) {
      grey.push_back(Rgba8CodeValue(static_cast<std::uint8_t>(code), srgb));
    }
    const std::vector<std::uint8_t> rgba = EncodeRgba8(grey, 1, srgb);
    for (int code = 0; code < 256; ++code) {
      ASSERT_EQ(rgba[code * 4], code) << srgb;
      ASSERT_EQ(rgba[code * 4 + 3], 255);
    }
    std::vector<float> rgb{0.3f, 0.0f, 1.5f, std::nanf(""), 0.2f, 0.4f, 0.01f, 0.5f, 0.99f};
    RoundToRgba8Codes(rgb, 3, srgb);
    EXPECT_TRUE(std::isnan(rgb[3]) && std::isnan(rgb[4]) && std::isnan(rgb[5]));
    EXPECT_EQ(rgb[2], 1.0f);
    EXPECT_EQ(rgb[1], 0.0f);
    const std::vector<std::uint8_t> codes = EncodeRgba8(rgb, 3, srgb);
    std::vector<float> again = rgb;
    RoundToRgba8Codes(again, 3, srgb);
    for (std::size_t i = 0; i < rgb.size(); ++i) {
      if (!std::isnan(rgb[i])) {
        EXPECT_EQ(again[i], rgb[i]) << i;
      }
    }
    for (int p = 0; p < 3; ++p) {
      if (p == 1) continue;
      for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb[p * 3 + c], Rgba8CodeValue(codes[p * 4 + c], srgb));
    }
  }
  std::vector<float> alpha(4, 0.5f);
  EXPECT_THROW(RoundToRgba8Codes(alpha, 4, true), std::invalid_argument);
}

}  // namespace
}  // namespace planet

namespace planet {
namespace {

// A raster whose values are its own pixel coordinates (bilinear interpolation
// reproduces them exactly) shows the error of the interpolated coordinates
// directly: it stays within ResampleOptions::max_coordinate_error.
TEST_F(ResampleTest, InterpolatedCoordinatesStayWithinTheirErrorBound) {
  std::unique_ptr<RasterSource> sources[2];
  for (int axis = 0; axis < 2; ++axis) {
    TestTiff t;
    t.width = 1200;
    t.height = 1200;
    t.west = -60;
    t.north = 60;
    t.lon_step = t.lat_step = 0.1;
    for (int j = 0; j < t.height; ++j) {
      for (int i = 0; i < t.width; ++i) t.values.push_back((axis == 0 ? i : j) + 0.5);
    }
    const std::string path = Path("coord" + std::to_string(axis) + ".tif");
    WriteTestTiff(path, t);
    sources[axis] = RasterSource::Open(path);
  }
  const Body wgs84;
  for (const auto& info : AllMappingMethods()) {
    const Mapping m(info.method);
    for (double tolerance : {0.01, 0.1}) {
      ResampleOptions approx, exact;
      approx.max_coordinate_error = tolerance;
      exact.max_coordinate_error = 0;
      const FaceGrid grid = FaceGrid::WholeFace(0, 240);
      for (const auto& source : sources) {
        const std::vector<float> a = Resample(*source, wgs84, m, grid, approx);
        const std::vector<float> e = Resample(*source, wgs84, m, grid, exact);
        double worst = 0;
        for (std::size_t k = 0; k < a.size(); ++k) {
          worst = std::max(worst, double(std::fabs(a[k] - e[k])));
        }
        EXPECT_LE(worst, tolerance + 2e-4) << info.name;  // + float rounding of the values
      }
    }
  }
}

// The same on a global raster, for every face: the poles (where longitude
// turns round a point), the antimeridian and both diagonals of every face.
// Pixels within 2 input pixels of the antimeridian or a pole are skipped
// (the coordinate raster is not linear there: its taps wrap).
TEST_F(ResampleTest, InterpolatedCoordinatesStayWithinTheirErrorBoundOnEveryFace) {
  const int w = 1440, h = 720;
  std::unique_ptr<RasterSource> sources[2];
  for (int axis = 0; axis < 2; ++axis) {
    TestTiff t;
    t.width = w;
    t.height = h;
    t.lon_step = t.lat_step = 0.25;
    t.tile = 256;
    for (int j = 0; j < t.height; ++j) {
      for (int i = 0; i < t.width; ++i) t.values.push_back((axis == 0 ? i : j) + 0.5);
    }
    const std::string path = Path("global" + std::to_string(axis) + ".tif");
    WriteTestTiff(path, t);
    sources[axis] = RasterSource::Open(path);
  }
  const Body wgs84;
  for (const auto& info : AllMappingMethods()) {
    const Mapping m(info.method);
    for (Face face = 0; face < kFaceCount; ++face) {
      const FaceGrid grid = FaceGrid::WholeFace(face, 192);
      ResampleOptions exact;
      exact.max_coordinate_error = 0;
      exact.max_supersample = 1;
      const std::vector<float> ex = Resample(*sources[0], wgs84, m, grid, exact);
      const std::vector<float> ey = Resample(*sources[1], wgs84, m, grid, exact);
      for (double tolerance : {0.01, 0.1}) {
        ResampleOptions approx = exact;
        approx.max_coordinate_error = tolerance;
        double worst = 0;
        for (int axis = 0; axis < 2; ++axis) {
          const std::vector<float> a = Resample(*sources[axis], wgs84, m, grid, approx);
          const std::vector<float>& e = axis == 0 ? ex : ey;
          for (std::size_t k = 0; k < a.size(); ++k) {
            // Where the pixel lies in the raster, by the exact chain.
            const int i = static_cast<int>(k % grid.width), j = static_cast<int>(k / grid.width);
            const LatLon ll = PixelLatLon(wgs84, m, grid, i, j);
            const double x = (ll.lon + 180) / 0.25, y = (90 - ll.lat) / 0.25;
            if (!(x > 2 && x < w - 2 && y > 2 && y < h - 2)) continue;
            worst = std::max(worst, double(std::fabs(a[k] - e[k])));
          }
        }
        EXPECT_LE(worst, tolerance + 2e-4) << info.name << " face " << face;
      }
    }
  }
}

// ResampleRows hands over every row once, with the values Resample gives.
TEST_F(ResampleTest, RowsGoToTheSinkOnceWithResamplesValues) {
  auto source = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  const Body wgs84;
  const Mapping m(MappingMethod::kQsc);
  const FaceGrid grid = FaceGrid::WholeFace(4, 200);
  ResampleOptions o;
  o.threads = 2;
  const std::vector<float> want = Resample(*source, wgs84, m, grid, o);
  std::vector<float> got(want.size(), -1);
  std::vector<int> seen(grid.height, 0);
  std::mutex mutex;
  ResampleRows(*source, wgs84, m, grid, o, [&](int row0, int row1, const float* values) {
    std::lock_guard lock(mutex);
    ASSERT_LE(0, row0);
    ASSERT_LT(row0, row1);
    ASSERT_LE(row1, grid.height);
    for (int j = row0; j < row1; ++j) ++seen[j];
    std::memcpy(&got[static_cast<std::size_t>(row0) * grid.width], values,
                sizeof(float) * grid.width * (row1 - row0));
  });
  for (int j = 0; j < grid.height; ++j) EXPECT_EQ(seen[j], 1) << j;
  EXPECT_EQ(0, std::memcmp(got.data(), want.data(), want.size() * sizeof(float)));
}

// ResamplePixels gives the pixels of its rectangles the very bits Resample
// of the whole grid gives them (pyramid borders copy them bit for bit), and
// leaves the others alone.
TEST_F(ResampleTest, PixelsOfRectanglesAreThoseOfTheWholeGrid) {
  auto elevation = RasterSource::Open(PLANET_DATA_DIR "/etopo5.tif");
  RasterOpenOptions imagery_options;
  imagery_options.extent = Extent{};
  auto imagery = RasterSource::Open(PLANET_DATA_DIR "/marble_bluemarble.jpg", imagery_options);
  const Body wgs84;
  for (const RasterSource* source : {elevation.get(), imagery.get()}) {
    const int nc = source->spec().channels;
    for (MappingMethod method : {MappingMethod::kQsc, MappingMethod::kAlgebraic}) {
      const Mapping m(method);
      for (const TileKey& key : {TileKey(4, 2, 1, 2), TileKey(0, 1, 0, 0), TileKey(1, 3, 7, 3)}) {
        const int n = 160;
        const double step = 1.0 / (n * key.tiles_per_side());
        const FaceGrid grid{key.face(), key.x() * n * step, key.y() * n * step, step, n, n};
        ResampleOptions o;
        o.threads = 1;
        const std::vector<float> whole = Resample(*source, wgs84, m, grid, o);
        const PixelRect rects[] = {{0, 0, n, 2}, {0, n - 2, n, n}, {0, 0, 2, n}, {n - 2, 0, n, n},
                                   {70, 90, 75, 93}};
        std::vector<float> part(whole.size(), -7.0f);
        ResamplePixels(*source, wgs84, m, grid, o, rects, part.data());
        int inside = 0;
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            bool in = false;
            for (const PixelRect& r : rects) in = in || (i >= r.x0 && i < r.x1 && j >= r.y0 && j < r.y1);
            const std::size_t k = (static_cast<std::size_t>(j) * n + i) * nc;
            for (int c = 0; c < nc; ++c) {
              if (in) {
                ASSERT_EQ(0, std::memcmp(&part[k + c], &whole[k + c], sizeof(float)))
                    << key.ToString() << " " << i << "," << j;
              } else {
                ASSERT_EQ(part[k + c], -7.0f) << i << "," << j;
              }
            }
            inside += in;
          }
        }
        EXPECT_EQ(inside, 4 * 2 * n - 4 * 2 * 2 + 5 * 3);  // four 2-pixel strips and the small one
      }
    }
  }
}

}  // namespace
}  // namespace planet
