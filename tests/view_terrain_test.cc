// planet-view's CPU side: camera, fly-through, residency books, bounding
// volumes, culling and level of detail, the tile loader, tile URL templates.
// No OpenGL.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <algorithm>
#include <limits>
#include <set>

#include "camera.h"
#include "planet/pyramid.h"
#include "terrain.h"
#include "tile_residency.h"
#include "tile_upload.h"

namespace planet::view {
namespace {

constexpr double kDegree = std::numbers::pi / 180;

glm::dvec3 ToGlm(const Vec3& v) { return {v.x, v.y, v.z}; }

TEST(CameraTest, LooksAlongHeadingAndPitch) {
  const Body body;
  // Straight down over (0, 0): forward -X, image up north (+Z), right east (+Y).
  const Camera down(body, {0, 0, 1e6, 0, -90}, 400, 300);
  EXPECT_NEAR(glm::length(down.forward() - glm::dvec3(-1, 0, 0)), 0, 1e-12);
  EXPECT_NEAR(glm::length(down.up() - glm::dvec3(0, 0, 1)), 0, 1e-12);
  EXPECT_NEAR(glm::length(down.right() - glm::dvec3(0, 1, 0)), 0, 1e-12);
  EXPECT_NEAR(glm::length(down.eye() - glm::dvec3(body.equatorial_radius() + 1e6, 0, 0)), 0, 1e-6);
  // Level, heading east.
  const Camera east(body, {0, 0, 1e6, 90, 0}, 400, 300);
  EXPECT_NEAR(glm::length(east.forward() - glm::dvec3(0, 1, 0)), 0, 1e-12);
  EXPECT_NEAR(glm::length(east.up() - glm::dvec3(1, 0, 0)), 0, 1e-12);
}

TEST(CameraTest, ProjectionAgreesWithPixelRays) {
  const Body body;
  const Camera camera(body, {30, 40, 2e6, 20, -50}, 320, 200, 60, 1);
  const glm::dmat4 vp = camera.ViewProjection();
  for (const auto& [i, j] : {std::pair{0, 0}, std::pair{319, 0}, std::pair{160, 100}, std::pair{17, 183}}) {
    const glm::dvec3 ray = camera.PixelRay(i, j);
    for (double distance : {10.0, 1e5, 3e7}) {
      const glm::dvec4 clip = vp * glm::dvec4(distance * ray, 1);
      const glm::dvec3 ndc = glm::dvec3(clip) / clip.w;
      // Back to the pixel centre, and reversed depth near / distance along the axis.
      EXPECT_NEAR((ndc.x + 1) / 2 * 320, i + 0.5, 1e-6);
      EXPECT_NEAR((1 - ndc.y) / 2 * 200, j + 0.5, 1e-6);
      EXPECT_NEAR(ndc.z, 1 / (distance * glm::dot(ray, camera.forward())), 1e-12);
    }
  }
  // Every plane holds the pixel rays; the near plane leaves out what is
  // behind the eye, the left plane what is far to the left.
  for (const Plane& p : camera.frustum()) {
    EXPECT_GT(p.Distance(camera.eye() + 1e4 * camera.PixelRay(5, 5)), 0);
  }
  EXPECT_LT(camera.frustum()[4].Distance(camera.eye() - 1e4 * camera.forward()), 0);
  EXPECT_LT(camera.frustum()[0].Distance(camera.eye() + 1e4 * (camera.forward() - 2.0 * camera.right())), 0);
}

TEST(CameraTest, FlyThroughFollowsAGreatCircle) {
  const CameraPose start{10, 20, 5e5, 30, -40};
  const CameraPose same = FlyThroughPose(start, 60, 2e6, 0);
  EXPECT_NEAR(same.lat, 10, 1e-12);
  EXPECT_NEAR(same.lon, 20, 1e-12);
  EXPECT_NEAR(same.heading, 30, 1e-9);
  EXPECT_NEAR(same.altitude, 5e5, 1e-6);
  auto up = [](const CameraPose& p) {
    return glm::dvec3(std::cos(p.lat * kDegree) * std::cos(p.lon * kDegree),
                      std::cos(p.lat * kDegree) * std::sin(p.lon * kDegree), std::sin(p.lat * kDegree));
  };
  const CameraPose end = FlyThroughPose(start, 60, 2e6, 1);
  EXPECT_NEAR(std::acos(glm::dot(up(start), up(end))) / kDegree, 60, 1e-9);
  EXPECT_NEAR(end.altitude, 2e6, 1e-6);
  EXPECT_EQ(end.pitch, -40);
  // Halfway: half the arc, the geometric mean altitude, on the same great circle.
  const CameraPose mid = FlyThroughPose(start, 60, 2e6, 0.5);
  EXPECT_NEAR(std::acos(glm::dot(up(start), up(mid))) / kDegree, 30, 1e-9);
  EXPECT_NEAR(mid.altitude, 1e6, 1e-6);
  EXPECT_NEAR(glm::dot(glm::cross(up(start), up(end)), up(mid)), 0, 1e-12);
}

TEST(TileResidencyTest, EvictsTheLeastRecentlyUsedButNotThisFramesOrPinned) {
  TileResidency books(3);
  const TileKey root(0, 0, 0, 0), a(0, 1, 0, 0), b(0, 1, 1, 0), c(0, 1, 0, 1), d(0, 1, 1, 1);
  const TileValueRange range{1, 2};
  std::set<int> layers;
  layers.insert(*books.Insert(root, range, true, 1));
  layers.insert(*books.Insert(a, range, false, 1));
  layers.insert(*books.Insert(b, range, false, 2));
  EXPECT_EQ(layers, (std::set<int>{0, 1, 2}));
  // Each used in frame 2 or pinned: no layer for a fourth tile in frame 2.
  books.Touch(a, 2);
  EXPECT_FALSE(books.Insert(c, range, false, 2).has_value());
  // Frame 3, with b used again: a is the least recently used and goes, never
  // the pinned root.
  books.Touch(b, 3);
  const std::optional<int> layer = books.Insert(c, range, false, 3);
  ASSERT_TRUE(layer.has_value());
  EXPECT_EQ(books.Find(a), nullptr);
  EXPECT_NE(books.Find(root), nullptr);
  EXPECT_NE(books.Find(b), nullptr);
  EXPECT_EQ(books.Find(c)->layer, *layer);
  EXPECT_EQ(books.evictions(), 1u);
  // The deepest resident ancestor-or-self within a level limit.
  const TileKey deep(0, 5, 31, 31);  // under d = (0, 1, 1, 1)
  EXPECT_EQ(books.FindDeepest(deep, 30)->key, root);
  books.Insert(d, range, false, 4);
  EXPECT_EQ(books.FindDeepest(deep, 30)->key, d);
  EXPECT_EQ(books.FindDeepest(deep, 0)->key, root);
  books.MarkAbsent(deep);
  EXPECT_TRUE(books.IsAbsent(deep));
  EXPECT_FALSE(books.IsAbsent(d));
}

// The volumes culling uses (the library's ComputeTileBounds) enclose the
// mesh the vertex shader draws: the G x G grid's corners placed as
// terrain.vert places them, at both ends of the height range, and the
// skirts below.
TEST(TerrainTest, BoundsHoldTheTilesMesh) {
  const Body body = Body::Ellipsoid(6378137, 5800000);
  for (const char* method : {"qsc", "gnomonic", "tangent"}) {
    const Mapping mapping = Mapping::FromName(method);
    Terrain terrain(body, mapping, -1e4, {});
    const int g = terrain.options().grid;
    for (const TileKey& tile : {TileKey(0, 0, 0, 0), TileKey(4, 0, 0, 0), TileKey(2, 3, 7, 0),
                                TileKey(5, 6, 0, 63), TileKey(1, 12, 1000, 3000)}) {
      const double lo = -8000, hi = 40000, skirt = 5000;
      const TileBounds& bounds = terrain.Bounds(tile, lo, hi, skirt);
      const glm::dvec3 centre = ToGlm(bounds.sphere.centre);
      const TileUVBounds b = GetTileUVBounds(tile);
      double worst = 0;
      int outside_box = 0;
      for (int j = 0; j <= g; ++j) {
        for (int i = 0; i <= g; ++i) {
          const UV<double> uv = mapping.Inverse(b.u_min + (b.u_max - b.u_min) * i / g,
                                                b.v_max - (b.v_max - b.v_min) * j / g);
          const Vec3 p0 = body.DirectionToSurface(FaceUVToDirection(b.face, uv.u, uv.v));
          const Vec3 n = body.SurfaceNormal(p0);
          const bool edge = i == 0 || j == 0 || i == g || j == g;
          for (double h : {lo, hi, lo - skirt}) {
            if (h == lo - skirt && !edge) continue;
            const Vec3 p{p0.x + h * n.x, p0.y + h * n.y, p0.z + h * n.z};
            worst = std::max(worst, glm::length(ToGlm(p) - centre) / bounds.sphere.radius);
            outside_box += !bounds.box.Contains(p);
          }
        }
      }
      EXPECT_LE(worst, 1.0) << method << " " << tile.ToString();
      EXPECT_GT(worst, 0.99) << method << " " << tile.ToString();  // and tight
      EXPECT_EQ(outside_box, 0) << method << " " << tile.ToString();
    }
  }
}

TEST(TerrainTest, HorizonHidesTheFarSideOnly) {
  const Body body = Body::Sphere(6e6);
  Terrain terrain(body, Mapping(), 0, {});
  const glm::dvec3 eye(1.2e7, 0, 0);
  // A small sphere at the antipode, and one just beyond the tangent point.
  EXPECT_TRUE(terrain.BehindHorizon(eye, {-6e6, 0, 0}, 1e5));
  const double tangent = std::acos(6e6 / 1.2e7);  // 60 degrees from the sub-eye point
  auto at = [](double angle, double r) { return glm::dvec3(r * std::cos(angle), r * std::sin(angle), 0); };
  EXPECT_TRUE(terrain.BehindHorizon(eye, at(tangent + 0.2, 6e6), 1e4));
  EXPECT_FALSE(terrain.BehindHorizon(eye, at(tangent - 0.05, 6e6), 1e4));
  // A mountain behind the horizon that rises above the eye's tangent line.
  EXPECT_FALSE(terrain.BehindHorizon(eye, at(tangent + 0.2, 6.9e6), 1e4));
  // Big spheres reach over it.
  EXPECT_FALSE(terrain.BehindHorizon(eye, at(tangent + 0.2, 6e6), 2e6));
  // A lower occluder (deep valleys) hides less.
  Terrain deep(body, Mapping(), -1e6, {});
  EXPECT_FALSE(deep.BehindHorizon(eye, at(tangent + 0.05, 6e6), 1e4));
}

// A residency with every level-0 tile resident (height range 0 .. 0).
struct Pyramid {
  TileResidency books{64};
  Pyramid() {
    for (Face f = 0; f < kFaceCount; ++f) books.Insert(TileKey(f, 0, 0, 0), {0, 0}, true, 1);
  }
};

TEST(TerrainTest, RefinesWithDistanceAndPixelError) {
  const Body body;
  Pyramid elevation;
  const TerrainLayer layer{&elevation.books, 12, 256};
  int previous_deepest = -1;
  for (double altitude : {2e7, 2e6, 2e5, 2e4}) {
    Terrain terrain(body, Mapping::FromName("qsc"), 0, {});
    const TerrainSelection s =
        terrain.Select(Camera(body, {40, 10, altitude, 0, -90}, 640, 480), layer, {});
    EXPECT_GT(s.stats.drawn, 0u);
    EXPECT_GE(s.stats.deepest, previous_deepest);  // nearer, deeper
    previous_deepest = s.stats.deepest;
    // Only level 0 is resident: deeper drawn tiles want theirs, coarser first.
    EXPECT_EQ(s.wanted_elevation.empty(), s.stats.deepest == 0);
    for (std::size_t k = 1; k < s.wanted_elevation.size(); ++k) {
      EXPECT_LE(s.wanted_elevation[k - 1].level(), s.wanted_elevation[k].level());
    }
  }
  EXPECT_GE(previous_deepest, 10);
  // A smaller pixel error draws more tiles; the deepest level is a ceiling.
  TerrainOptions fine;
  fine.pixel_error = 0.5;
  Terrain a(body, Mapping(), 0, {}), b(body, Mapping(), 0, fine);
  const Camera camera(body, {0, 0, 3e6, 0, -60}, 640, 480);
  EXPECT_GT(b.Select(camera, layer, {}).stats.drawn, a.Select(camera, layer, {}).stats.drawn);
  const TerrainLayer shallow{&elevation.books, 2, 256};
  EXPECT_LE(b.Select(camera, shallow, {}).stats.deepest, 2);
}

TEST(TerrainTest, CullsWhatTheCameraCannotSee) {
  const Body body;
  Pyramid elevation;
  const TerrainLayer layer{&elevation.books, 8, 256};
  Terrain terrain(body, Mapping::FromName("qsc"), 0, {});
  // Looking away from the planet: nothing.
  const TerrainSelection away = terrain.Select(Camera(body, {0, 0, 1e6, 0, 90}, 320, 240), layer, {});
  EXPECT_EQ(away.stats.drawn, 0u);
  EXPECT_GT(away.stats.culled_frustum, 0u);
  // Low over the surface, looking at the horizon: the far side is culled by
  // the horizon, and every drawn tile is in front of the eye.
  const Camera low(body, {0, 0, 1e4, 0, 0}, 320, 240);
  const TerrainSelection s = terrain.Select(low, layer, {});
  EXPECT_GT(s.stats.drawn, 0u);
  EXPECT_GT(s.stats.culled_horizon + s.stats.culled_frustum, 0u);
  for (const TileDraw& d : s.draws) {
    const LatLon c = TileCenter(body, Mapping::FromName("qsc"), d.key);
    EXPECT_LT(std::fabs(c.lon), 90) << d.key.ToString();  // not the far hemisphere
  }
  // Front to back.
  for (std::size_t k = 1; k < s.draws.size(); ++k) {
    EXPECT_LE(s.draws[k - 1].distance, s.draws[k].distance);
  }
}

TEST(TerrainTest, SkirtsReachTheLowestHeightAndBelowTheCoarsestChords) {
  const Body body;
  TileResidency books(8);
  books.Insert(TileKey(0, 0, 0, 0), {-100, 2000}, true, 1);
  const TerrainLayer layer{&books, 0, 256};
  TerrainOptions options;
  options.exaggeration = 3;
  Terrain terrain(body, Mapping(), -5000, options);
  const TerrainSelection s = terrain.Select(Camera(body, {0, 0, 2e7, 0, -90}, 64, 64), layer, {});
  ASSERT_FALSE(s.draws.empty());
  const double sag = body.equatorial_radius() *
                     (1 - std::cos(0.5 * MaxPixelAngle(Mapping(), 1, 0) / options.grid));
  for (const TileDraw& d : s.draws) {
    if (d.key.face() != 0) continue;  // the others have no data: heights 0
    EXPECT_NEAR(d.skirt, (2000 - -5000) * 3 + sag, 1e-6);
  }
  options.skirts = false;
  Terrain bare(body, Mapping(), -5000, options);
  for (const TileDraw& d : bare.Select(Camera(body, {0, 0, 2e7, 0, -90}, 64, 64), layer, {}).draws) {
    EXPECT_EQ(d.skirt, 0);
  }
}

// Tiles from memory: level-1 tiles of face 0 hold their x + 10 y (one pixel
// missing in tile (0, 1, 1, 1)), (0, 1, 0, 1) is absent, (0, 1, 1, 0) is corrupt.
class MemoryGeneration : public PyramidGeneration {
 public:
  explicit MemoryGeneration(PyramidManifest m) : PyramidGeneration(std::move(m), "0000beef") {}
  std::optional<StoredBytes> Read(const TileKey& tile) const override {
    if (tile == TileKey(0, 1, 0, 1)) return std::nullopt;
    if (tile == TileKey(0, 1, 1, 0)) return StoredBytes{std::vector<std::uint8_t>(7, 0), 0};
    const TileFormat& f = manifest().format;
    std::vector<float> values(f.sample_count(), static_cast<float>(tile.x() + 10 * tile.y()));
    if (tile == TileKey(0, 1, 1, 1)) values[5] = std::numeric_limits<float>::quiet_NaN();
    return StoredBytes{EncodeElevationTile(f, values).bytes, 0};
  }
};

class MemorySource : public TileSource {
 public:
  MemorySource() {
    PyramidManifest m;
    m.format.layout = {64, 1};
    m.format.type = TileDataType::kFloat32;
    m.format.encoding = TileEncoding::kRaw;
    generation_ = std::make_shared<MemoryGeneration>(m);
  }
  const std::string& name() const override { return name_; }
  std::shared_ptr<const PyramidGeneration> current() const override { return generation_; }
  bool Refresh() override { return false; }

 private:
  std::string name_ = "memory";
  std::shared_ptr<const PyramidGeneration> generation_;
};

// The viewer's tiles come through the library's streamer: what it uploads
// for present, absent and corrupt tiles.
TEST(TileUploadTest, StreamedTilesBecomeGpuTiles) {
  TileStreamer streamer(std::make_shared<MemorySource>(), {.threads = 2});
  const std::vector<TileKey> keys = {TileKey(0, 1, 0, 0), TileKey(0, 1, 1, 0), TileKey(0, 1, 0, 1),
                                     TileKey(0, 1, 1, 1)};
  std::vector<TileRequest> requests;
  for (const TileKey& k : keys) requests.push_back(streamer.Request(k));
  for (TileRequest& r : requests) {
    SCOPED_TRACE(r.key().ToString());
    const auto t = r.Wait();
    if (r.key() == TileKey(0, 1, 0, 1)) {
      ASSERT_TRUE(t);
      EXPECT_FALSE(t->present);
    } else if (r.key() == TileKey(0, 1, 1, 0)) {
      EXPECT_FALSE(t);
      EXPECT_EQ(r.status(), TileRequestStatus::kFailed);
      EXPECT_NE(r.error().find("memory: tile 0/1/1/0 of version 0000beef"), std::string::npos) << r.error();
    } else {
      ASSERT_TRUE(t && t->present) << r.error();
      const GpuTile g = PrepareForGpu(*t);
      EXPECT_EQ(g.elevation.size(), 66u * 66u);
      const float v = static_cast<float>(r.key().x() + 10 * r.key().y());
      EXPECT_EQ(g.elevation[100], v);
      // A missing value is drawn at height 0: the range takes it in.
      EXPECT_EQ(g.range.min, r.key() == TileKey(0, 1, 1, 1) ? 0.0f : v);
      EXPECT_EQ(g.range.max, v);
      EXPECT_EQ(t->range.min, v);  // the streamer's own range: valid values only
    }
  }
  const TileStreamerStats stats = streamer.stats();
  EXPECT_EQ(stats.loaded, 2u);
  EXPECT_EQ(stats.absent, 1u);
  EXPECT_EQ(stats.failed, 1u);
}

TEST(TileSourceTest, ExpandsUrlTemplates) {
  EXPECT_EQ(ExpandTileUrlTemplate("/tiles/{face}/{level}/{x}/{y}.f32s?v=1becd671",
                                  TileKey(4, 3, 5, 7)),
            "/tiles/4/3/5/7.f32s?v=1becd671");
  EXPECT_EQ(ExpandTileUrlTemplate("{x}{x}-{y}{level}{face}{z}", TileKey(2, 10, 1023, 9)),
            "10231023-9102{z}");
}

}  // namespace
}  // namespace planet::view
