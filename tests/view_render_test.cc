// planet-view end to end: pyramids built by planet-tile from synthetic
// rasters, rendered headless, checked pixel by pixel against a CPU ray cast.
//
// The imagery's colour encodes latitude and longitude (triangle waves, so
// that filtering keeps them), the elevation is a smooth known function, and
// the body is a strongly flattened ellipsoid. At sampled pixels the rendered
// colour must be the colour of the place that a ray cast through that pixel
// against the displaced ellipsoid hits: this checks the mapping in the
// shaders, the tile placement, the heights along the ellipsoid normals and
// the camera together. A second test looks for background pixels inside the
// planet's silhouette (cracks between tiles) at views of a cube corner, a
// pole and along the horizon.
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "cli_test_util.h"
#include "http_test_client.h"
#include "planet/body.h"
#include "test_geotiff.h"

namespace planet::testing {
namespace {

constexpr double kDegree = std::numbers::pi / 180;
constexpr double kA = 6378137, kB = 5800000;  // b / a = 0.909: normals differ from rays
constexpr double kExaggeration = 10;
constexpr double kWave = 20;  // degrees: period of the colour's triangle waves
constexpr int kWidth = 320, kHeight = 240;
constexpr double kFov = 45;

// The elevation everywhere, metres: smooth, continuous at the poles and the
// antimeridian, -6000 .. 6000.
double Elevation(double lat, double lon) {
  const double c = std::cos(lat * kDegree);
  return 4000 * std::sin(2 * lon * kDegree) * c * c + 2000 * std::sin(3 * lat * kDegree);
}
constexpr double kHighest = 6000;  // the field lies within -6000 .. kHighest

// Rough elevation for the crack test: Elevation plus up to +-3000 m of
// noise, one value per 0.25-degree cell (cell x, y from the north-west), so
// that neighbouring tiles of different levels disagree along their edges.
double RoughElevation(int x, int y) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return Elevation(89.875 - 0.25 * y, -179.875 + 0.25 * x) +
         3000 * (static_cast<double>(h % 20001) / 10000 - 1);
}
constexpr double kRoughLowest = -9000;

// 0 .. 255 .. 0 over one period `period` of x (degrees).
double Triangle(double x, double period) {
  const double f = x / period - std::floor(x / period);
  return 255 * (1 - std::fabs(2 * f - 1));
}
// The colour of the synthetic imagery at (lat, lon): R longitude, G
// latitude (fine, period kWave), B longitude (coarse, once around).
std::array<double, 3> Colour(double lat, double lon) {
  return {Triangle(lon, kWave), Triangle(lat, kWave), Triangle(lon + 180, 360)};
}
// d colour / d degree where the triangle wave of period `period` rises
// (+) or falls (-) at x.
double Slope(double x, double period) {
  const double f = x / period - std::floor(x / period);
  return (f < 0.5 ? 510 : -510) / period;
}
// Distance in degrees from x to the nearest fold of the wave (where it
// turns, and filtering rounds it off).
double FromFold(double x, double period) {
  const double h = period / 2;
  const double r = x / h - std::floor(x / h);
  return std::min(r, 1 - r) * h;
}

// The camera of docs/renderer.md, written out again from its definition.
struct TestCamera {
  glm::dvec3 eye, forward, right, up;
  double tx, ty;
  TestCamera(const Body& body, double lat, double lon, double alt, double heading, double pitch) {
    const Vec3 e = body.GeodeticToEcef(lat, lon, alt);
    eye = {e.x, e.y, e.z};
    const double sl = std::sin(lat * kDegree), cl = std::cos(lat * kDegree);
    const double so = std::sin(lon * kDegree), co = std::cos(lon * kDegree);
    const glm::dvec3 east(-so, co, 0), north(-sl * co, -sl * so, cl), upward(cl * co, cl * so, sl);
    auto dir = [&](double h, double p) {
      return std::cos(p * kDegree) * (std::sin(h * kDegree) * east + std::cos(h * kDegree) * north) +
             std::sin(p * kDegree) * upward;
    };
    forward = dir(heading, pitch);
    up = dir(heading, pitch + 90);
    right = glm::cross(forward, up);
    ty = std::tan(0.5 * kFov * kDegree);
    tx = ty * kWidth / kHeight;
  }
  glm::dvec3 Ray(int i, int j) const {
    const double x = 2 * (i + 0.5) / kWidth - 1, y = 1 - 2 * (j + 0.5) / kHeight;
    return glm::normalize(forward + x * tx * right + y * ty * up);
  }
};

// The first t > 0 with eye + t ray on the ellipsoid of radii (a, a, b).
std::optional<double> HitEllipsoid(const glm::dvec3& eye, const glm::dvec3& ray, double a,
                                   double b) {
  const glm::dvec3 s(1 / a, 1 / a, 1 / b);
  const glm::dvec3 o = eye * s, d = ray * s;
  const double qa = glm::dot(d, d), qb = 2 * glm::dot(o, d), qc = glm::dot(o, o) - 1;
  const double disc = qb * qb - 4 * qa * qc;
  if (disc < 0) return std::nullopt;
  const double t = (-qb - std::sqrt(disc)) / (2 * qa);
  if (t > 0) return t;
  return std::nullopt;
}

struct Hit {
  double lat, lon;
};

// The first point of the ray on the terrain: height above the ellipsoid
// (along its normal) equal to the exaggerated elevation there.
std::optional<Hit> CastRay(const Body& body, const glm::dvec3& eye, const glm::dvec3& ray) {
  const double top = kHighest * kExaggeration + 1000;
  const std::optional<double> enter = HitEllipsoid(eye, ray, kA + top, kB + top);
  if (!enter) return std::nullopt;
  auto above = [&](double t) {
    const glm::dvec3 p = eye + t * ray;
    double height = 0;
    const LatLon ll = body.EcefToGeodetic({p.x, p.y, p.z}, &height);
    return height - kExaggeration * Elevation(ll.lat, ll.lon);
  };
  const double step = 2000;
  double t0 = *enter;
  if (above(t0) < 0) return std::nullopt;  // the eye is inside the shell: not these views
  for (double t1 = t0 + step; t1 < *enter + 3e7; t0 = t1, t1 += step) {
    if (above(t1) >= 0) continue;
    for (int k = 0; k < 40; ++k) {
      const double mid = 0.5 * (t0 + t1);
      (above(mid) >= 0 ? t0 : t1) = mid;
    }
    const glm::dvec3 p = eye + t0 * ray;
    const LatLon ll = body.EcefToGeodetic({p.x, p.y, p.z});
    return Hit{ll.lat, ll.lon};
  }
  return std::nullopt;
}

struct View {
  const char* name;
  double lat, lon, alt, heading, pitch;
  /// Degrees around the colour waves' folds left out of the comparison: at
  /// least the texel size of the levels the view draws (filtering rounds
  /// the folds off over about a texel).
  double fold_margin = 0.6;
  /// planet-view's --pixel-error: the screen-space error its level of
  /// detail allows.
  double pixel_error = 2;
  std::string CameraOption() const {
    char text[128];
    std::snprintf(text, sizeof text, "%.17g,%.17g,%.17g,%.17g,%.17g", lat, lon, alt, heading, pitch);
    return text;
  }
};

std::vector<std::uint8_t> ReadRgb(const std::string& path, int* width, int* height) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return {};
  *width = in->spec().width;
  *height = in->spec().height;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(*width) * *height * 3);
  in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, rgb.data());
  return rgb;
}

class ViewRenderTest : public ::testing::Test {
 protected:
  // The pyramids, built once for the suite.
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                     ("planet_view_test_" + std::to_string(getpid())));
    std::filesystem::remove_all(*dir_);
    std::filesystem::create_directories(*dir_);
    // Elevation: 1-degree float32 grid of pixel-is-area cells.
    TestTiff e;
    e.width = 360;
    e.height = 180;
    e.lon_step = e.lat_step = 1;
    for (int y = 0; y < e.height; ++y) {
      for (int x = 0; x < e.width; ++x) e.values.push_back(Elevation(89.5 - y, -179.5 + x));
    }
    WriteTestTiff(Path("elevation.tif"), e);
    TestTiff rough = e;
    rough.width = 1440;
    rough.height = 720;
    rough.lon_step = rough.lat_step = 0.25;
    rough.values.clear();
    for (int y = 0; y < rough.height; ++y) {
      for (int x = 0; x < rough.width; ++x) rough.values.push_back(RoughElevation(x, y));
    }
    WriteTestTiff(Path("rough.tif"), rough);
    // Imagery: 0.25-degree RGB8.
    TestTiff c;
    c.width = 1440;
    c.height = 720;
    c.channels = 3;
    c.bits = 8;
    c.sample_format = SAMPLEFORMAT_UINT;
    c.lon_step = c.lat_step = 0.25;
    for (int y = 0; y < c.height; ++y) {
      for (int x = 0; x < c.width; ++x) {
        for (double v : Colour(89.875 - 0.25 * y, -179.875 + 0.25 * x)) {
          c.values.push_back(std::round(v));
        }
      }
    }
    WriteTestTiff(Path("imagery.tif"), c);
    const std::string body = "--body=6378137,5800000";
    // Elevation stops at level 2, imagery goes to 4: tiles of levels 3 and
    // 4 draw heights from their level-2 ancestors.
    for (const auto& [input, output, level] :
         {std::tuple{"elevation.tif", "elevation", "2"}, std::tuple{"imagery.tif", "imagery", "3"},
          std::tuple{"rough.tif", "rough", "4"}}) {
      const CommandResult r = RunPlanetTile({"build", Path(input), "-o", Path(output), body,
                                             "--tile-size", "64", "--max-level", level, "-j", "2"});
      ASSERT_EQ(r.status, 0) << r.err;
    }
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static std::string Path(const std::string& name) { return (*dir_ / name).string(); }

  // Renders `view` with `extra` options, from the pyramids `elevation` and
  // `imagery` (paths or URLs; names are taken in the suite's directory);
  // the image's RGB codes.
  std::vector<std::uint8_t> Render(const View& view, const std::vector<std::string>& extra,
                                   std::string* out = nullptr,
                                   const std::string& elevation = "elevation",
                                   const std::string& imagery = "imagery") {
    const std::string png = Path(std::string(view.name) + ".png");
    auto where = [](const std::string& p) { return p.rfind("http://", 0) == 0 ? p : Path(p); };
    std::vector<std::string> args = {where(elevation), "--imagery", where(imagery),
                                     "--headless", "--out", png,
                                     "--size", std::to_string(kWidth) + "x" + std::to_string(kHeight),
                                     "--camera", view.CameraOption(),
                                     "--exaggeration", std::to_string(kExaggeration)};
    if (std::find(extra.begin(), extra.end(), "--pixel-error") == extra.end()) {
      args.insert(args.end(), {"--pixel-error", std::to_string(view.pixel_error)});
    }
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = RunProgram(PLANET_VIEW_PATH, args);
    EXPECT_EQ(r.status, 0) << r.err;
    if (out) *out = r.out;
    int w = 0, h = 0;
    std::vector<std::uint8_t> rgb = ReadRgb(png, &w, &h);
    EXPECT_EQ(w, kWidth);
    EXPECT_EQ(h, kHeight);
    return rgb;
  }

  // Renders `view` of the rough terrain, lit, on a magenta background, and
  // counts the background pixels whose ray meets the ellipsoid below the
  // lowest the terrain can be (a crack shows the background through it:
  // surfaces and skirts face outwards, so the planet's inside is never drawn).
  struct HoleCount {
    int inside = 0, holes = 0, background = 0;
  };
  HoleCount FindHoles(const View& view, const std::vector<std::string>& extra) {
    std::vector<std::string> options = {"--background", "255,0,255"};
    options.insert(options.end(), extra.begin(), extra.end());
    const std::vector<std::uint8_t> rgb = Render(view, options, nullptr, "rough");
    HoleCount count;
    if (rgb.size() != std::size_t{kWidth} * kHeight * 3) return count;
    const double inner = kRoughLowest * kExaggeration - 2000;
    const TestCamera camera(body_, view.lat, view.lon, view.alt, view.heading, view.pitch);
    for (int j = 0; j < kHeight; ++j) {
      for (int i = 0; i < kWidth; ++i) {
        const std::uint8_t* px = &rgb[(static_cast<std::size_t>(j) * kWidth + i) * 3];
        const bool background = px[0] == 255 && px[1] == 0 && px[2] == 255;
        count.background += background;
        if (!HitEllipsoid(camera.eye, camera.Ray(i, j), kA + inner, kB + inner)) continue;
        ++count.inside;
        count.holes += background;
      }
    }
    return count;
  }

  static std::filesystem::path* dir_;
  const Body body_ = Body::Ellipsoid(kA, kB);
};
std::filesystem::path* ViewRenderTest::dir_ = nullptr;

const View kFaceView{"face", 10, 20, 3.0e6, 30, -70};
const View kCornerView{"corner", 35.2643897, 45, 4.0e6, 0, -90};  // faces 0, 2 and 4 meet below
const View kPoleView{"pole", 90, 0, 3.0e6, 0, -90};
const View kObliqueCornerView{"ocorner", 25, 35, 1.0e6, 45, -35};  // towards the corner of 0, 2, 4
const View kObliquePoleView{"opole", 70, -60, 1.0e6, 20, -30};     // towards the north pole
// Limb, antimeridian; levels 1 and 2. At 2 px level 1 suffices (its texels,
// 0.36 degrees, are under a pixel there: the tiles' bounds are the mesh's,
// not inflated), and its bilinear error exceeds the 0.15 degrees checked.
const View kGlobeView{"globe", -30, 170, 1.5e7, 0, -90, 2.0, 1.0};
const View kHorizonView{"horizon", 20, -45, 2.0e5, 50, -8};        // levels 0 to 4 at once
const View kLowPoleView{"lowpole", 80, 135, 3.0e5, 0, -15};        // towards the pole, along an edge

TEST_F(ViewRenderTest, ColourMatchesTheRayCastPlace) {
  for (const View& view : {kFaceView, kCornerView, kPoleView, kGlobeView}) {
    SCOPED_TRACE(view.name);
    std::string out;
    const std::vector<std::uint8_t> rgb = Render(view, {"--no-lighting"}, &out);
    ASSERT_EQ(rgb.size(), std::size_t{kWidth} * kHeight * 3);
    // A CI-sized render: a few hundred thousand triangles at most.
    unsigned long tiles = 0, triangles = 0;
    ASSERT_EQ(std::sscanf(out.c_str(), "frame: %lu tiles, %lu triangles", &tiles, &triangles), 2)
        << out;
    EXPECT_LE(triangles, 400000u);

    const TestCamera camera(body_, view.lat, view.lon, view.alt, view.heading, view.pitch);
    int checked_lat = 0, checked_lon = 0;
    double max_lat = 0, max_lon = 0, sum_lat = 0, sum_lon = 0, max_coarse = 0;
    for (int j = 4; j < kHeight; j += 8) {
      for (int i = 4; i < kWidth; i += 8) {
        const std::optional<Hit> hit = CastRay(body_, camera.eye, camera.Ray(i, j));
        // Away from the silhouette: the neighbours hit the terrain too.
        if (!hit || !CastRay(body_, camera.eye, camera.Ray(i - 2, j)) ||
            !CastRay(body_, camera.eye, camera.Ray(i + 2, j)) ||
            !CastRay(body_, camera.eye, camera.Ray(i, j - 2)) ||
            !CastRay(body_, camera.eye, camera.Ray(i, j + 2))) {
          continue;
        }
        const std::uint8_t* px = &rgb[(static_cast<std::size_t>(j) * kWidth + i) * 3];
        const std::array<double, 3> want = Colour(hit->lat, hit->lon);
        // Latitude from G, in degrees of error; longitude from R where its
        // wave is not too fine for the pixels (near the poles it is). Both
        // as angles on the ground.
        if (FromFold(hit->lat, kWave) > view.fold_margin) {
          const double e = (px[1] - want[1]) / Slope(hit->lat, kWave);
          max_lat = std::max(max_lat, std::fabs(e));
          sum_lat += e;
          ++checked_lat;
        }
        if (FromFold(hit->lon, kWave) > view.fold_margin && std::fabs(hit->lat) < 75) {
          // As an angle on the ground, like the latitude's.
          const double e = (px[0] - want[0]) / Slope(hit->lon, kWave) * std::cos(hit->lat * kDegree);
          max_lon = std::max(max_lon, std::fabs(e));
          sum_lon += e;
          ++checked_lon;
        }
        if (FromFold(hit->lon + 180, 360) > 3 && std::fabs(hit->lat) < 75) {
          max_coarse = std::max(max_coarse, std::fabs(px[2] - want[2]));
        }
      }
    }
    std::printf("%-8s %5d lat samples: max %.3f, mean %+.4f deg; %5d lon samples: max %.3f, "
                "mean %+.4f deg; coarse max %.1f codes\n",
                view.name, checked_lat, max_lat, sum_lat / std::max(checked_lat, 1), checked_lon,
                max_lon, sum_lon / std::max(checked_lon, 1), max_coarse);
    EXPECT_GT(checked_lat, 200);
    EXPECT_GT(checked_lon, 100);
    // A texel of the deepest imagery level is about 0.18 degrees.
    EXPECT_LT(max_lat, 0.15);
    EXPECT_LT(max_lon, 0.15);
    EXPECT_LT(std::fabs(sum_lat / checked_lat), 0.02);
    EXPECT_LT(std::fabs(sum_lon / checked_lon), 0.02);
    EXPECT_LT(max_coarse, 4);
  }
}

// Coarse meshes and a lax pixel error: tiles of different levels then
// disagree along their edges by many pixels (the default settings leave
// gaps of about a pixel, if any).
const std::vector<std::string> kCoarse = {"--grid", "4", "--pixel-error", "8"};

TEST_F(ViewRenderTest, NoBackgroundInsideTheSilhouette) {
  const std::vector<View> all = {kObliqueCornerView, kObliquePoleView, kGlobeView, kHorizonView,
                                 kLowPoleView};
  // Coarse settings only where the silhouette is made of fine tiles: from
  // afar a coarse mesh's chords cut inside the ellipsoid that the check uses,
  // which the pixel error allows (no crack, but background there too).
  const std::vector<View> near = {kObliqueCornerView, kObliquePoleView};
  for (const auto& [settings, views] : {std::pair{std::vector<std::string>{}, all},
                                        std::pair{kCoarse, near}}) {
    for (const View& view : views) {
      SCOPED_TRACE(std::string(view.name) + (settings.empty() ? "" : ", coarse"));
      const HoleCount h = FindHoles(view, settings);
      std::printf("%-8s %-7s %6d pixels inside the silhouette, %d holes; %d background pixels\n",
                  view.name, settings.empty() ? "" : "coarse", h.inside, h.holes, h.background);
      EXPECT_GT(h.inside, kWidth * kHeight / 4);
      EXPECT_GT(h.background, 0);  // the sky is there, in the colour looked for
      EXPECT_EQ(h.holes, 0);
    }
  }
}

// Without skirts the same check finds the cracks between tiles of
// different levels: it can see them.
TEST_F(ViewRenderTest, CracksShowWithoutSkirts) {
  for (const View& view : {kObliqueCornerView, kObliquePoleView}) {
    SCOPED_TRACE(view.name);
    std::vector<std::string> settings = kCoarse;
    settings.push_back("--no-skirts");
    const HoleCount h = FindHoles(view, settings);
    std::printf("%-8s no skirts: %d holes among %d pixels\n", view.name, h.holes, h.inside);
    EXPECT_GT(h.holes, 5);
  }
}

// The same frame from `planet-tile serve` over HTTP as from the pyramids
// on disk, pixel for pixel.
TEST_F(ViewRenderTest, RendersTheSameOverHttp) {
  ServerProcess elevation({Path("elevation"), "--port", "0"});
  ServerProcess imagery({Path("imagery"), "--port", "0"});
  ASSERT_GT(elevation.port(), 0) << elevation.output();
  ASSERT_GT(imagery.port(), 0) << imagery.output();
  auto url = [](const ServerProcess& s) { return "http://127.0.0.1:" + std::to_string(s.port()); };
  const std::vector<std::uint8_t> local = Render(kCornerView, {});
  const std::vector<std::uint8_t> remote =
      Render(kCornerView, {}, nullptr, url(elevation), url(imagery) + "/");
  ASSERT_EQ(local.size(), std::size_t{kWidth} * kHeight * 3);
  EXPECT_TRUE(local == remote);
  // No server there: one message, exit status 1, no image.
  const std::string png = Path("none.png");
  const CommandResult r = RunProgram(PLANET_VIEW_PATH, {"http://127.0.0.1:1", "--headless",
                                                        "--out", png});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("http://127.0.0.1:1: cannot reach the server"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(png));
}

}  // namespace
}  // namespace planet::testing
