// Tile geometry (planet/tile_geometry.h) and the body's local frames:
// lattice points where the coordinate chain puts them, at their heights;
// shared edges bit-identical across tile and cube-face edges; bounding
// volumes that hold every triangle of every tile of a real pyramid.
#include "planet/tile_geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "planet/store.h"
#include "test_pyramid.h"

namespace planet {
namespace {

Vec3 Sub(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double Norm(const Vec3& a) { return std::sqrt(Dot(a, a)); }
bool SameBits(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

TEST(BodyFrames, NormalsAndEastNorthUpAreTheEllipsoids) {
  for (const Body& body : {Body(), Body::Sphere(), Body::Mars()}) {
    for (double lat : {-90.0, -60.0, -1e-9, 0.0, 33.3, 89.999, 90.0}) {
      for (double lon : {-180.0, -45.0, 0.0, 100.0, 179.9}) {
        const Vec3 n = body.GeodeticNormal(lat, lon);
        EXPECT_NEAR(Norm(n), 1, 1e-15);
        // The ellipsoid's normal at the surface point of that place.
        const Vec3 s = body.SurfaceNormal(body.GeodeticToEcef(lat, lon));
        EXPECT_NEAR(Norm(Sub(n, s)), 0, 1e-12) << lat << " " << lon;
        const Body::LocalFrame f = body.EastNorthUp(lat, lon);
        EXPECT_NEAR(Norm(Sub(f.up, n)), 0, 1e-15);
        EXPECT_NEAR(Dot(f.east, f.north), 0, 1e-15);
        EXPECT_NEAR(Dot(f.east, f.up), 0, 1e-15);
        EXPECT_NEAR(Norm(Sub(Cross(f.east, f.north), f.up)), 0, 1e-15);  // right-handed
        // Heights move along up: GeographicLib gives the same place back.
        const Vec3 p = body.GeodeticToEcef(lat, lon);
        double h = 0;
        const LatLon back = body.EcefToGeodetic({p.x + 1234 * n.x, p.y + 1234 * n.y, p.z + 1234 * n.z}, &h);
        EXPECT_NEAR(h, 1234, 1e-6);
        EXPECT_NEAR(back.lat, lat, 1e-9);
      }
    }
  }
  // At the poles up is exactly the axis.
  const Vec3 north = Body().GeodeticNormal(90, 17);
  EXPECT_EQ(north.x, 0);
  EXPECT_EQ(north.y, 0);
  EXPECT_EQ(north.z, 1);
}

TEST(TileSurface, LatticePointsLieWhereTheChainPutsThemAtTheirHeights) {
  const Body body;
  for (const char* name : {"qsc", "gnomonic", "algebraic"}) {
    const Mapping mapping = Mapping::FromName(name);
    const TileLayout layout{16, 2};
    for (const TileKey& tile : {TileKey(0, 2, 1, 2), TileKey(4, 1, 0, 1), TileKey(5, 3, 7, 0)}) {
      std::vector<float> heights(20 * 20);
      for (std::size_t k = 0; k < heights.size(); ++k) heights[k] = static_cast<float>(k % 37) * 100 - 900;
      TileGridOptions o;
      o.heights = heights;
      o.exaggeration = 2;
      o.places = true;
      const TileGrid g = TileSurfaceGrid(body, mapping, tile, layout, o);
      ASSERT_EQ(g.side, 20);
      ASSERT_EQ(g.positions.size(), 400u);
      const TileUVBounds b = GetTileUVBounds(tile);
      for (int j = 0; j < 20; ++j) {
        for (int i = 0; i < 20; ++i) {
          const std::size_t k = static_cast<std::size_t>(j) * 20 + i;
          double h = 0;
          const LatLon at = body.EcefToGeodetic(g.positions[k], &h);
          EXPECT_NEAR(h, heights[k] * 2.0, 1e-6) << name << " " << tile.ToString() << " " << i << "," << j;
          EXPECT_NEAR(at.lat, g.places[k].lat, 1e-9);
          // Interior points: the place of the pixel centre's (u', v').
          if (i >= 2 && i < 18 && j >= 2 && j < 18) {
            const double u = b.u_min + (i - 2 + 0.5) / 16 * (b.u_max - b.u_min);
            const double v = b.v_max - (j - 2 + 0.5) / 16 * (b.v_max - b.v_min);
            const LatLon want = FaceUVToLatLon(body, mapping, {tile.face(), u, v});
            EXPECT_NEAR(at.lat, want.lat, 1e-9);
            EXPECT_NEAR(std::remainder(at.lon - want.lon, 360.0), 0, 1e-9);
          }
        }
      }
    }
  }
}

TEST(TileSurface, CornerLatticesShareTheirEdgesBitForBit) {
  const Body body;
  const Mapping mapping = Mapping::FromName("qsc");
  const TileLayout layout{8, 1};
  const int side = 9;
  auto grid = [&](const TileKey& t) {
    TileGridOptions o;
    o.lattice = TileLattice::kPixelCorners;
    return TileSurfaceGrid(body, mapping, t, layout, o);
  };
  // Every pair of tiles of level 2 that share an edge: the points along the
  // edge, matched by position, are the same bits.
  int pairs = 0, shared = 0;
  for (Face f = 0; f < kFaceCount; ++f) {
    for (std::uint32_t y = 0; y < 4; ++y) {
      for (std::uint32_t x = 0; x < 4; ++x) {
        const TileKey a(f, 2, x, y);
        const TileGrid ga = grid(a);
        for (const TileKey& b : a.EdgeNeighbors()) {
          const TileGrid gb = grid(b);
          ++pairs;
          for (int k = 0; k < 4 * (side - 1); ++k) {
            const Vec3& p = ga.positions[TileGrid::RingIndex(side, k)];
            double nearest = 1e300;
            const Vec3* match = nullptr;
            for (int m = 0; m < 4 * (side - 1); ++m) {
              const Vec3& q = gb.positions[TileGrid::RingIndex(side, m)];
              const double d = Norm(Sub(p, q));
              if (d < nearest) {
                nearest = d;
                match = &q;
              }
            }
            if (nearest < 1.0) {  // on the shared edge (others are a tile away)
              ++shared;
              EXPECT_TRUE(SameBits(p, *match)) << a.ToString() << " / " << b.ToString() << " point " << k
                                               << " differs by " << nearest << " m";
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(pairs, 96 * 4);
  EXPECT_EQ(shared, 96 * 4 * side);
}

TEST(TileSurface, SkirtsHangBelowTheRingAndBadOptionsAreRefused) {
  const Body body;
  const Mapping mapping;
  TileGridOptions o;
  o.lattice = TileLattice::kPixelCorners;
  o.skirt_depth = 500;
  const TileGrid g = TileSurfaceGrid(body, mapping, TileKey(3, 1, 1, 0), {4, 1}, o);
  ASSERT_EQ(g.positions.size(), 25u + 16u);
  for (int k = 0; k < 16; ++k) {
    const int edge = TileGrid::RingIndex(5, k);
    double h = 0;
    body.EcefToGeodetic(g.positions[25 + k], &h);
    EXPECT_NEAR(h, -500, 1e-6);
    EXPECT_TRUE(SameBits(g.normals[25 + k], g.normals[edge]));
  }
  EXPECT_EQ(TileGrid::RingIndex(5, 0), 0);
  EXPECT_EQ(TileGrid::RingIndex(5, 4), 4);
  EXPECT_EQ(TileGrid::RingIndex(5, 8), 24);
  EXPECT_EQ(TileGrid::RingIndex(5, 12), 20);
  EXPECT_EQ(TileGrid::RingIndex(5, 15), 5);
  std::vector<float> wrong(3);
  o.heights = wrong;
  EXPECT_THROW(TileSurfaceGrid(body, mapping, TileKey(3, 1, 1, 0), {4, 1}, o), std::invalid_argument);
  o.heights = {};
  o.exaggeration = -1;
  EXPECT_THROW(TileSurfaceGrid(body, mapping, TileKey(3, 1, 1, 0), {4, 1}, o), std::invalid_argument);
}

// Every tile of the ETOPO5 pyramid: its corner mesh (heights from
// CornerHeights, exaggerated, with skirts) lies within its bounds, at every
// vertex and at random points of every triangle; neighbours' corner heights
// agree bit for bit along shared edges.
TEST(TileBoundsTest, EveryTileOfARealPyramidLiesWithinItsBounds) {
  const auto dir = testing::SuiteDir("tile_bounds");
  const auto store = testing::BuildEtopoPyramid((dir / "etopo").string(), Mapping::FromName("qsc"), 2);
  const PyramidManifest& m = store->manifest();
  const Body body = m.GetBody();
  const Mapping mapping = m.GetMapping();
  const TileLayout layout = m.format.layout;
  const int side = layout.tile_size + 1;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> unit(0, 1);
  int tiles = 0;
  double tightest = 1e300;
  for (int level = 0; level <= m.max_level; ++level) {
    for (std::uint64_t id : store->TileIds(level)) {
      const TileKey key = TileKey::FromId(id);
      const TileValueRange range = *store->ValueRange(key);
      const std::vector<float> heights = CornerHeights(*store->ReadTile(key), layout, key);
      for (double exaggeration : {1.0, 20.0}) {
        const double skirt = 2000 * exaggeration;
        TileBoundsOptions bo;
        bo.layout = layout;
        bo.min_height = range.min;
        bo.max_height = range.max;
        bo.exaggeration = exaggeration;
        bo.skirt_depth = skirt;
        const TileBounds b = ComputeTileBounds(body, mapping, key, bo);
        TileGridOptions go;
        go.lattice = TileLattice::kPixelCorners;
        go.heights = heights;
        go.exaggeration = exaggeration;
        go.skirt_depth = skirt;
        const TileGrid g = TileSurfaceGrid(body, mapping, key, layout, go);
        auto inside = [&](const Vec3& p) {
          return b.box.Contains(p, 1e-6) && Norm(Sub(p, b.sphere.centre)) <= b.sphere.radius + 1e-6;
        };
        for (const Vec3& p : g.positions) ASSERT_TRUE(inside(p)) << key.ToString();
        // Points of the triangles (two per quad) and of the skirt quads.
        for (int s = 0; s < 2000; ++s) {
          const int i = static_cast<int>(unit(rng) * (side - 1)), j = static_cast<int>(unit(rng) * (side - 1));
          const Vec3& p0 = g.positions[static_cast<std::size_t>(j) * side + i];
          const Vec3& p1 = g.positions[static_cast<std::size_t>(j) * side + i + 1];
          const Vec3& p2 = g.positions[static_cast<std::size_t>(j + 1) * side + i];
          double w1 = unit(rng), w2 = unit(rng);
          if (w1 + w2 > 1) {
            w1 = 1 - w1;
            w2 = 1 - w2;
          }
          const Vec3 q = {p0.x + w1 * (p1.x - p0.x) + w2 * (p2.x - p0.x),
                          p0.y + w1 * (p1.y - p0.y) + w2 * (p2.y - p0.y),
                          p0.z + w1 * (p1.z - p0.z) + w2 * (p2.z - p0.z)};
          ASSERT_TRUE(inside(q)) << key.ToString();
        }
        tightest = std::min(tightest, b.sphere.radius);
      }
      ++tiles;
    }
  }
  EXPECT_EQ(tiles, 6 * (1 + 4 + 16));
  EXPECT_GT(tightest, 0);
  // Neighbours' corner heights along shared edges, across cube edges too.
  int compared = 0;
  for (std::uint64_t id : store->TileIds(1)) {
    const TileKey a = TileKey::FromId(id);
    const auto ga = TileSurfaceGrid(body, mapping, a, layout,
                                    {TileLattice::kPixelCorners, {}, 1, 0, false});
    const std::vector<float> ha = CornerHeights(*store->ReadTile(a), layout, a);
    for (const TileKey& b : a.EdgeNeighbors()) {
      const auto gb = TileSurfaceGrid(body, mapping, b, layout,
                                      {TileLattice::kPixelCorners, {}, 1, 0, false});
      const std::vector<float> hb = CornerHeights(*store->ReadTile(b), layout, b);
      for (int k = 0; k < 4 * (side - 1); ++k) {
        const int ia = TileGrid::RingIndex(side, k);
        for (int l = 0; l < 4 * (side - 1); ++l) {
          const int ib = TileGrid::RingIndex(side, l);
          if (SameBits(ga.positions[ia], gb.positions[ib])) {
            ++compared;
            EXPECT_EQ(ha[ia], hb[ib]) << a.ToString() << " " << b.ToString() << " ring " << k << " / " << l;
            break;
          }
        }
      }
    }
  }
  EXPECT_EQ(compared, 24 * 4 * side);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace planet
