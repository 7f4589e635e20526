// planet-view: renders the pyramids that `planet-tile build` exports.
//
//   planet-view PYRAMID [--imagery PYRAMID2] [--headless --out frame.png]
//               [--size WxH] [--camera lat,lon,altitude_m[,heading,pitch]]
//               [--frames N] ...
//
// PYRAMID (a directory, a SQLite archive or a `planet-tile serve` URL) is
// elevation, or imagery when it is the only one. See docs/renderer.md.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "camera.h"
#include "gl_context.h"
#include "planet/image_io.h"
#include "planet/raster.h"
#include "viewer.h"
#ifdef PLANET_VIEW_WINDOW
#include "window.h"
#endif

namespace planet::view {
namespace {

/// Bad command-line input: exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::string pyramid, imagery, out;
  bool headless = false;
  std::string size = "1280x720";
  std::string camera;
  double fov = 45;
  double exaggeration = 1;
  double pixel_error = 2;
  int grid = 32;
  int frames = 0;
  double fly = 30;
  std::optional<double> fly_altitude;
  int uploads_per_frame = 8;
  int gpu_mb = 256;
  int threads = 2;
  bool no_lighting = false;
  std::string sun;
  std::string background = "0,0,0";
  bool no_skirts = false;
  int max_tiles = 4096;
};

// The comma-separated numbers of `text` (option `name`): between `min` and
// `max` of them, each finite.
std::vector<double> ParseNumbers(const std::string& text, const std::string& name,
                                 std::size_t min, std::size_t max) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string part = text.substr(start, comma - start);
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (part.empty() || used != part.size() || !std::isfinite(value)) {
      throw UsageError(name + " wants comma-separated numbers, got '" + text + "'");
    }
    out.push_back(value);
    start = comma + 1;
  }
  if (out.size() < min || out.size() > max) {
    throw UsageError(name + " wants " + std::to_string(min) +
                     (max > min ? " to " + std::to_string(max) : "") + " numbers, got '" + text +
                     "'");
  }
  return out;
}

CameraPose ParseCamera(const std::string& text, const Body& body) {
  CameraPose pose;
  pose.altitude = 2.24 * body.equatorial_radius();  // the whole planet in a 45-degree view
  if (text.empty()) return pose;
  const std::vector<double> v = ParseNumbers(text, "--camera", 3, 5);
  if (std::fabs(v[0]) > 90) throw UsageError("--camera latitude must lie in [-90, 90]");
  if (!(v[2] > 0)) throw UsageError("--camera altitude must be above the ellipsoid (> 0 m)");
  pose.lat = v[0];
  pose.lon = v[1];
  pose.altitude = v[2];
  if (v.size() > 3) pose.heading = v[3];
  if (v.size() > 4) {
    if (std::fabs(v[4]) > 90) throw UsageError("--camera pitch must lie in [-90, 90]");
    pose.pitch = v[4];
  }
  return pose;
}

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t k = static_cast<std::size_t>(std::lround(p * (v.size() - 1)));
  return v[k];
}

std::uint64_t TilesLoaded(const Viewer& viewer) {
  std::uint64_t n = 0;
  for (const PyramidStream* s : {viewer.elevation(), viewer.imagery()}) {
    if (s) n += s->streamer->stats().loaded;
  }
  return n;
}

std::size_t TileErrors(const Viewer& viewer) {
  std::size_t n = 0;
  for (const PyramidStream* s : {viewer.elevation(), viewer.imagery()}) {
    if (!s) continue;
    for (const std::string& e : s->errors) std::fprintf(stderr, "planet-view: warning: %s\n", e.c_str());
    n += s->errors.size();
  }
  return n;
}

void WriteImage(Viewer& viewer, const std::string& path) {
  const std::vector<std::uint8_t> rgba = viewer.renderer().ReadPixels();
  std::vector<std::uint8_t> rgb(rgba.size() / 4 * 3);
  for (std::size_t i = 0, j = 0; i < rgba.size(); i += 4, j += 3) {
    std::copy_n(rgba.data() + i, 3, rgb.data() + j);
  }
  WritePng8(path, viewer.width(), viewer.height(), 3, rgb);
}

void PrintFrameHeader() {
  std::printf("%6s %8s %8s %8s %8s %8s %6s %10s %9s %10s %7s %7s %7s\n", "frame", "ms", "upload",
              "select", "draw", "gpu", "tiles", "triangles", "vertices", "fragments", "deepest",
              "uploads", "wanted");
}

void PrintFrame(int i, const FrameStats& s) {
  std::printf("%6d %8.2f %8.2f %8.2f %8.2f %8.2f %6zu %10zu %9llu %10llu %7d %7zu %7zu\n", i,
              1e3 * s.seconds, 1e3 * s.upload_seconds, 1e3 * s.select_seconds,
              1e3 * s.draw_seconds, 1e3 * s.gpu.gpu_seconds, s.terrain.drawn, s.triangles,
              static_cast<unsigned long long>(s.gpu.vertices),
              static_cast<unsigned long long>(s.gpu.fragments), s.terrain.deepest, s.uploads,
              s.wanted);
}

double LoaderBusySeconds(const Viewer& viewer) {
  double busy = 0;
  for (const PyramidStream* s : {viewer.elevation(), viewer.imagery()}) {
    if (s) busy += s->streamer->stats().read_seconds;
  }
  return busy;
}

// Statistics of a run of frames (after the level-0 tiles), printed at its end.
struct Flight {
  explicit Flight(const Viewer& viewer)
      : loaded_before(TilesLoaded(viewer)), busy_before(LoaderBusySeconds(viewer)) {}
  std::uint64_t loaded_before;
  double busy_before;
  std::vector<double> ms, gpu_ms;
  std::vector<double> triangles;
  double seconds = 0, vertices = 0, fragments = 0;

  void Add(const FrameStats& s) {
    ms.push_back(1e3 * s.seconds);
    gpu_ms.push_back(1e3 * s.gpu.gpu_seconds);
    triangles.push_back(static_cast<double>(s.triangles));
    seconds += s.seconds;
    vertices += static_cast<double>(s.gpu.vertices);
    fragments += static_cast<double>(s.gpu.fragments);
  }
  void Print(const Viewer& viewer) const {
    if (ms.empty()) return;
    const double mean_ms = std::accumulate(ms.begin(), ms.end(), 0.0) / ms.size();
    const double mean_tris = std::accumulate(triangles.begin(), triangles.end(), 0.0) / triangles.size();
    const std::uint64_t loaded = TilesLoaded(viewer) - loaded_before;
    const double busy = LoaderBusySeconds(viewer) - busy_before;
    std::printf("frames %zu at %d x %d: frame ms mean %.2f, median %.2f, p95 %.2f, max %.2f "
                "(%.1f frames/s)\n",
                ms.size(), viewer.width(), viewer.height(), mean_ms, Percentile(ms, 0.5),
                Percentile(ms, 0.95), *std::max_element(ms.begin(), ms.end()), 1e3 / mean_ms);
    std::printf("gpu ms (GL_TIME_ELAPSED) mean %.2f, median %.2f\n",
                std::accumulate(gpu_ms.begin(), gpu_ms.end(), 0.0) / gpu_ms.size(),
                Percentile(gpu_ms, 0.5));
    std::printf("triangles per frame mean %.0f, max %.0f; per frame %.0f vertices shaded, %.0f "
                "fragments (%.2f per pixel)\n",
                mean_tris, *std::max_element(triangles.begin(), triangles.end()),
                vertices / ms.size(), fragments / ms.size(),
                fragments / ms.size() / (static_cast<double>(viewer.width()) * viewer.height()));
    std::printf("tiles loaded %llu in %.2f s: %.1f tiles/s (loader threads %.2f ms per tile)\n",
                static_cast<unsigned long long>(loaded), seconds, loaded / std::max(seconds, 1e-9),
                loaded ? 1e3 * busy / loaded : 0.0);
  }
};

int Run(const Options& o) {
  int width = 0, height = 0;
  if (std::sscanf(o.size.c_str(), "%dx%d", &width, &height) != 2 || width < 1 || height < 1 ||
      width > 16384 || height > 16384 || o.size.find_first_not_of("0123456789x") != std::string::npos) {
    throw UsageError("--size wants WxH (1..16384 each), got '" + o.size + "'");
  }
  if (!(o.exaggeration >= 0)) throw UsageError("--exaggeration must be >= 0");
  if (!(o.pixel_error > 0)) throw UsageError("--pixel-error must be > 0");
  if (o.grid < 1 || o.grid > 256) throw UsageError("--grid must lie in 1..256");
  if (o.frames < 0) throw UsageError("--frames must be >= 0");
  if (o.uploads_per_frame < 1) throw UsageError("--uploads-per-frame must be >= 1");
  if (o.gpu_mb < 1) throw UsageError("--gpu-mb must be >= 1");
  if (o.threads < 1) throw UsageError("--threads must be >= 1");
  if (!(o.fov > 0 && o.fov < 180)) throw UsageError("--fov must lie in (0, 180) degrees");
  if (o.fly_altitude && !(*o.fly_altitude > 0)) throw UsageError("--fly-altitude must be > 0");
  if (o.headless && o.out.empty() && o.frames == 0) {
    throw UsageError("--headless needs --out FILE.png or --frames N");
  }
  ViewerOptions vo;
  vo.terrain.pixel_error = o.pixel_error;
  vo.terrain.exaggeration = o.exaggeration;
  vo.terrain.skirts = !o.no_skirts;
  vo.terrain.grid = o.grid;
  vo.terrain.max_tiles = static_cast<std::size_t>(std::max(o.max_tiles, 6));
  vo.render.width = width;
  vo.render.height = height;
  vo.render.lighting = !o.no_lighting;
  const std::vector<double> background = ParseNumbers(o.background, "--background", 3, 3);
  for (int c = 0; c < 3; ++c) {
    if (!(background[c] >= 0 && background[c] <= 255)) {
      throw UsageError("--background codes lie in 0..255, got '" + o.background + "'");
    }
    vo.render.background[c] = static_cast<std::uint8_t>(std::lround(background[c]));
  }
  vo.loader_threads = o.threads;
  vo.gpu_budget = static_cast<std::size_t>(o.gpu_mb) << 20;

  // The first pyramid is elevation, or imagery when it is the only one.
  std::shared_ptr<TileSource> first = OpenTileSource(o.pyramid);
  std::shared_ptr<TileSource> elevation, imagery;
  if (first->current()->manifest().kind == "imagery" && o.imagery.empty()) {
    imagery = std::move(first);
  } else {
    elevation = std::move(first);
    if (!o.imagery.empty()) imagery = OpenTileSource(o.imagery);
  }
  const Body body = (elevation ? *elevation : *imagery).current()->manifest().GetBody();
  const CameraPose start = ParseCamera(o.camera, body);
  if (!o.sun.empty()) {
    const std::vector<double> s = ParseNumbers(o.sun, "--sun", 2, 2);
    const Vec3 d = body.GeodeticToDirection(std::clamp(s[0], -90.0, 90.0), s[1]);
    vo.render.sun = glm::dvec3(d.x, d.y, d.z);
  }
  const double end_altitude = o.fly_altitude.value_or(start.altitude);
  auto camera_at = [&](const CameraPose& pose) {
    return Camera(body, pose, width, height, o.fov, 1.0);
  };

  if (o.headless) {
    HeadlessContext context;
    Viewer viewer(std::move(elevation), std::move(imagery), vo);
    std::fprintf(stderr, "planet-view: %s (EGL %s)\n", DescribeCurrentContext().c_str(),
                 context.platform().c_str());
    if (o.frames > 0) {
      PrintFrameHeader();
      Flight flight(viewer);
      for (int i = 0; i < o.frames; ++i) {
        const double t = o.frames > 1 ? static_cast<double>(i) / (o.frames - 1) : 0;
        const FrameStats s = viewer.RenderFrame(
            camera_at(FlyThroughPose(start, o.fly, end_altitude, t)),
            static_cast<std::size_t>(o.uploads_per_frame));
        PrintFrame(i, s);
        flight.Add(s);
      }
      flight.Print(viewer);
    } else {
      int frames = 0;
      // Level 0 is loaded already: the rest of the tiles, as fast as they come.
      const std::uint64_t before = TilesLoaded(viewer);
      const auto t0 = std::chrono::steady_clock::now();
      const FrameStats s = viewer.RenderComplete(camera_at(start), 1000, &frames);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const std::uint64_t loaded = TilesLoaded(viewer) - before;
      std::printf("frame: %zu tiles, %zu triangles, deepest level %d, %.2f ms; %d frames in %.2f s "
                  "to load %llu tiles (%.0f tiles/s; %zu still wanted)\n",
                  s.terrain.drawn, s.triangles, s.terrain.deepest, 1e3 * s.seconds, frames, seconds,
                  static_cast<unsigned long long>(loaded), loaded / std::max(seconds, 1e-9), s.wanted);
      if (s.wanted > 0) {
        std::fprintf(stderr, "planet-view: warning: the view wants more tiles than --gpu-mb %d "
                     "holds; the image shows coarser ones in places\n", o.gpu_mb);
      }
    }
    if (TileErrors(viewer) > 0) {
      std::fprintf(stderr, "planet-view: error: some tiles could not be read; no image written\n");
      return 1;
    }
    if (!o.out.empty()) {
      WriteImage(viewer, o.out);
      std::printf("wrote %s (%d x %d)\n", o.out.c_str(), width, height);
    }
    return 0;
  }

#ifdef PLANET_VIEW_WINDOW
  Window window(width, height, "planet-view " + o.pyramid);
  Viewer viewer(std::move(elevation), std::move(imagery), vo);
  std::fprintf(stderr, "planet-view: %s\n", DescribeCurrentContext().c_str());
  CameraPose pose = start;
  double seconds = 0;
  Flight flight(viewer);
  if (o.frames > 0) PrintFrameHeader();
  for (int i = 0; !window.ShouldClose() && (o.frames == 0 || i < o.frames); ++i) {
    if (o.frames > 0) {
      const double t = o.frames > 1 ? static_cast<double>(i) / (o.frames - 1) : 0;
      pose = FlyThroughPose(start, o.fly, end_altitude, t);
    }
    const FrameStats s = viewer.RenderFrame(camera_at(pose), static_cast<std::size_t>(o.uploads_per_frame));
    window.Present(viewer.renderer());
    if (o.frames > 0) {
      PrintFrame(i, s);
      flight.Add(s);
    }
    seconds = s.seconds;
    window.Navigate(pose, body.equatorial_radius(), o.fov, seconds);
  }
  flight.Print(viewer);
  if (!o.out.empty()) {
    WriteImage(viewer, o.out);
    std::printf("wrote %s (%d x %d)\n", o.out.c_str(), width, height);
  }
  return TileErrors(viewer) > 0 ? 1 : 0;
#else
  throw UsageError("this planet-view was built without GLFW (no window); use --headless");
#endif
}

}  // namespace
}  // namespace planet::view

int main(int argc, char** argv) {
  using planet::view::Options;
  Options o;
  CLI::App app{"planet-view: renders libplanet pyramids (elevation, imagery) with level of detail",
               "planet-view"};
  app.add_option("PYRAMID", o.pyramid,
                 "Elevation pyramid (directory, SQLite archive or http:// URL of planet-tile "
                 "serve); imagery when it is the only one")
      ->required();
  app.add_option("--imagery", o.imagery, "Imagery pyramid draped over the elevation");
  app.add_flag("--headless", o.headless, "Render offscreen through EGL (no display needed)");
  app.add_option("--out", o.out, "Write the (last) frame to this PNG");
  app.add_option("--size", o.size, "Image size WxH, pixels")->capture_default_str();
  app.add_option("--camera", o.camera,
                 "lat,lon,altitude_m[,heading,pitch]: geodetic degrees, metres above the "
                 "ellipsoid, degrees clockwise from north, degrees above the horizontal "
                 "(default: the whole planet from above lat 0, lon 0, looking down)");
  app.add_option("--fov", o.fov, "Vertical field of view, degrees")->capture_default_str();
  app.add_option("--exaggeration", o.exaggeration, "Height exaggeration")->capture_default_str();
  app.add_option("--pixel-error", o.pixel_error,
                 "Screen-space error allowed before a tile splits, pixels")
      ->capture_default_str();
  app.add_option("--grid", o.grid, "Mesh quads per tile side")->capture_default_str();
  app.add_option("--frames", o.frames,
                 "Render N frames while flying from --camera along its heading; print frame "
                 "times and tile statistics");
  app.add_option("--fly", o.fly, "Degrees of arc the --frames flight covers")->capture_default_str();
  app.add_option("--fly-altitude", o.fly_altitude,
                 "Altitude at the end of the flight, metres (default: the start's)");
  app.add_option("--uploads-per-frame", o.uploads_per_frame,
                 "Tiles per pyramid uploaded per frame while flying or in a window")
      ->capture_default_str();
  app.add_option("--gpu-mb", o.gpu_mb, "GPU memory for the tile texture pools, MiB")
      ->capture_default_str();
  app.add_option("--threads", o.threads, "Tile loading threads per pyramid")->capture_default_str();
  app.add_flag("--no-lighting", o.no_lighting, "Show imagery or ramp colours unlit");
  app.add_option("--sun", o.sun,
                 "lat,lon of the point under the sun (default: light from behind the camera)");
  app.add_option("--background", o.background, "Background colour r,g,b (sRGB codes 0..255)")
      ->capture_default_str();
  app.add_flag("--no-skirts", o.no_skirts, "Draw no skirts (shows the cracks they hide)");
  app.add_option("--max-tiles", o.max_tiles, "At most this many tiles per frame")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return planet::view::Run(o);
  } catch (const planet::view::UsageError& e) {
    std::fprintf(stderr, "planet-view: error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "planet-view: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "planet-view: error: %s\n", e.what());
    return 1;
  }
}
