// Coverings: every tile meeting the region is returned (checked on random
// points of the region) and every returned tile meets it (checked by a
// brute-force search over the tile for a point of the region).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "planet/tile.h"

namespace planet {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

double AngleDegrees(const Vec3& a, const Vec3& b) {
  const double cx = a.y * b.z - a.z * b.y, cy = a.z * b.x - a.x * b.z, cz = a.x * b.y - a.y * b.x;
  return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), a.x * b.x + a.y * b.y + a.z * b.z) /
         kDeg;
}

// Approximate distance in degrees from geodetic point g to the rectangle
// (0 inside).
double RectDistance(const LatLonRect& r, const LatLon& g) {
  const double dlat = std::max({r.lat_min - g.lat, g.lat - r.lat_max, 0.0});
  double width = r.lon_max - r.lon_min;
  if (width < 0) width += 360;
  if (r.lon_min == -180 && r.lon_max == 180) width = 360;
  double dlon = 0;
  if (width < 360) {
    double east = std::fmod(g.lon - r.lon_min + 720, 360);
    if (east > width) dlon = std::min(east - width, 360 - east) * std::cos(g.lat * kDeg);
  }
  return std::max(dlat, dlon);
}

struct Region {
  bool is_cap;
  SphericalCap cap;
  LatLonRect rect;
};

double DistanceTo(const Body& body, const Region& r, const Vec3& d) {
  if (r.is_cap) {
    return std::max(0.0,
                    AngleDegrees(d, body.GeodeticToDirection(r.cap.center.lat, r.cap.center.lon)) -
                        r.cap.radius);
  }
  return RectDistance(r.rect, body.DirectionToGeodetic(d));
}

// A random point of the region.
LatLon RandomPoint(const Body& body, const Region& r, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0, 1);
  while (true) {
    if (r.is_cap) {
      // Uniform in the cap: cos(angle) uniform in [cos(radius), 1] around
      // the centre direction c, in the frame (c, e1, e2).
      const Vec3 c = body.GeodeticToDirection(r.cap.center.lat, r.cap.center.lon);
      const Vec3 a = std::fabs(c.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
      Vec3 e1{a.y * c.z - a.z * c.y, a.z * c.x - a.x * c.z, a.x * c.y - a.y * c.x};
      const double n1 = std::sqrt(e1.x * e1.x + e1.y * e1.y + e1.z * e1.z);
      e1 = {e1.x / n1, e1.y / n1, e1.z / n1};
      const Vec3 e2{c.y * e1.z - c.z * e1.y, c.z * e1.x - c.x * e1.z, c.x * e1.y - c.y * e1.x};
      const double cos_r = std::cos(r.cap.radius * kDeg);
      const double ct = cos_r + (1 - cos_r) * unit(rng), st = std::sqrt(1 - ct * ct);
      const double phi = 2 * std::numbers::pi * unit(rng);
      const Vec3 d{ct * c.x + st * (std::cos(phi) * e1.x + std::sin(phi) * e2.x),
                   ct * c.y + st * (std::cos(phi) * e1.y + std::sin(phi) * e2.y),
                   ct * c.z + st * (std::cos(phi) * e1.z + std::sin(phi) * e2.z)};
      const LatLon g = body.DirectionToGeodetic(d);
      if (DistanceTo(body, r, body.GeodeticToDirection(g.lat, g.lon)) == 0) return g;
    } else {
      double width = r.rect.lon_max - r.rect.lon_min;
      if (width < 0) width += 360;
      if (r.rect.lon_min == -180 && r.rect.lon_max == 180) width = 360;
      const double s0 = std::sin(r.rect.lat_min * kDeg), s1 = std::sin(r.rect.lat_max * kDeg);
      const double lat = std::asin(std::clamp(s0 + (s1 - s0) * unit(rng), -1.0, 1.0)) / kDeg;
      return {std::clamp(lat, r.rect.lat_min, r.rect.lat_max),
              WrapLongitude(r.rect.lon_min + width * unit(rng))};
    }
  }
}

std::vector<TileKey> Cover(const Body& body, const Mapping& m, const Region& r, int level) {
  return r.is_cap ? TilesCoveringCap(body, m, r.cap, level)
                  : TilesCoveringRect(body, m, r.rect, level);
}

void CheckCovering(const Body& body, const Mapping& m, const Region& r, int level, unsigned seed) {
  const std::vector<TileKey> tiles = Cover(body, m, r, level);
  ASSERT_FALSE(tiles.empty());
  EXPECT_TRUE(std::is_sorted(tiles.begin(), tiles.end()));
  EXPECT_EQ(std::adjacent_find(tiles.begin(), tiles.end()), tiles.end());
  // Superset: random points of the region fall in returned tiles.
  std::mt19937_64 rng(seed);
  for (int i = 0; i < 200; ++i) {
    const LatLon p = RandomPoint(body, r, rng);
    const TileKey t = LocateTile(body, m, p.lat, p.lon, level);
    EXPECT_TRUE(std::binary_search(tiles.begin(), tiles.end(), t))
        << t.ToString() << " holds " << p.lat << ", " << p.lon << " of the region";
  }
  // Tight: each tile holds the region's centre or has a boundary point
  // within 1/50 of its size of the region.
  const LatLon centre = r.is_cap ? r.cap.center : RandomPoint(body, r, rng);
  constexpr int kGrid = 8;
  constexpr int kEdge = 100;
  const double tile_size = 90.0 / (1 << level);
  for (const TileKey& t : tiles) {
    const TileUVBounds b = GetTileUVBounds(t);
    auto at = [&](double fu, double fv) {
      const UV<double> s =
          m.Inverse(b.u_min + fu * (b.u_max - b.u_min), b.v_min + fv * (b.v_max - b.v_min));
      return DistanceTo(body, r, FaceUVToDirection(t.face(), s.u, s.v));
    };
    double best = LocateTile(body, m, centre.lat, centre.lon, level) == t ? 0 : INFINITY;
    for (int j = 0; j <= kGrid && best > 0; ++j) {
      for (int i = 0; i <= kGrid; ++i)
        best = std::min(best, at(double(i) / kGrid, double(j) / kGrid));
    }
    for (int i = 0; i <= kEdge && best > 0; ++i) {
      const double f = double(i) / kEdge;
      best = std::min({best, at(f, 0), at(f, 1), at(0, f), at(1, f)});
    }
    EXPECT_LE(best, tile_size / 50) << t.ToString() << " does not meet the region";
  }
}

std::vector<Mapping> SomeMappings() {
  return {Mapping(), Mapping(MappingMethod::kQsc), Mapping(MappingMethod::kAlgebraic),
          Mapping(MappingMethod::kNowell), Mapping(MappingMethod::kContCube)};
}

TEST(TilesCovering, CapsAreCoveredTightly) {
  const Body body;
  const std::vector<SphericalCap> caps = {
      {{46.55, 7.98}, 2}, {{90, 0}, 5},          {{-90, 0}, 12},    {{0, 180}, 3},
      {{35.26, 45}, 4},   {{-35.26, -135}, 1.5}, {{10, 44.9}, 0.7}, {{60, -100}, 25}};
  int seed = 0;
  for (const Mapping& m : SomeMappings()) {
    for (const SphericalCap& c : caps) {
      SCOPED_TRACE(m.ToString() + " cap at " + std::to_string(c.center.lat) + ", " +
                   std::to_string(c.center.lon));
      CheckCovering(body, m, {true, c, {}}, c.radius > 10 ? 5 : 7, ++seed);
    }
  }
}

TEST(TilesCovering, RectanglesAreCoveredTightly) {
  const Body body = Body::Mars();
  const std::vector<LatLonRect> rects = {
      {45, 48, 5, 10},     {80, 90, -180, 180}, {-90, -70, 20, 120}, {-5, 5, 170, -170},
      {30, 40, -180, 180}, {-10, 60, 40, 50},   {35, 36, 44, 46}};
  int seed = 100;
  for (const Mapping& m : SomeMappings()) {
    for (const LatLonRect& r : rects) {
      SCOPED_TRACE(m.ToString() + " rect " + std::to_string(r.lat_min) + ".." +
                   std::to_string(r.lat_max) + " x " + std::to_string(r.lon_min) + ".." +
                   std::to_string(r.lon_max));
      CheckCovering(body, m, {false, {}, r}, 6, ++seed);
    }
  }
}

// Exhaustively at a low level: no tile left out holds a sampled point of the
// region.
TEST(TilesCovering, NoTileLeftOutMeetsTheRegion) {
  const Body body;
  const std::vector<Region> regions = {{true, {{20, 40}, 30}, {}},
                                       {true, {{-80, 170}, 15}, {}},
                                       {false, {}, {-30, 50, 150, -100}},
                                       {false, {}, {60, 90, -180, 180}}};
  for (const Mapping& m : {Mapping(), Mapping(MappingMethod::kQsc)}) {
    for (const Region& r : regions) {
      const std::vector<TileKey> tiles = Cover(body, m, r, 3);
      for (Face f = 0; f < kFaceCount; ++f) {
        for (std::uint32_t y = 0; y < 8; ++y) {
          for (std::uint32_t x = 0; x < 8; ++x) {
            const TileKey t(f, 3, x, y);
            if (std::binary_search(tiles.begin(), tiles.end(), t)) continue;
            const TileUVBounds b = GetTileUVBounds(t);
            constexpr int kGrid = 32;
            for (int j = 0; j <= kGrid; ++j) {
              for (int i = 0; i <= kGrid; ++i) {
                const UV<double> s = m.Inverse(b.u_min + (b.u_max - b.u_min) * i / kGrid,
                                               b.v_min + (b.v_max - b.v_min) * j / kGrid);
                ASSERT_GT(DistanceTo(body, r, FaceUVToDirection(f, s.u, s.v)), 0)
                    << m.ToString() << ": " << t.ToString() << " meets the region";
              }
            }
          }
        }
      }
    }
  }
}

TEST(TilesCovering, WholeSphereAndSmallRegions) {
  const Body body;
  const Mapping m(MappingMethod::kQsc);
  EXPECT_EQ(TilesCoveringCap(body, m, {{12, 34}, 180}, 3).size(), 6u * 64);
  EXPECT_EQ(TilesCoveringRect(body, m, {}, 3).size(), 6u * 64);
  // A tiny cap around a tile's centre gives just that tile.
  const TileKey t(2, 10, 345, 678);
  const LatLon c = TileCenter(body, m, t);
  EXPECT_EQ(TilesCoveringCap(body, m, {c, 1e-4}, 10), std::vector<TileKey>{t});
  EXPECT_EQ(TilesCoveringRect(body, m, {c.lat, c.lat, c.lon, c.lon}, 10), std::vector<TileKey>{t});
  // A cap around a cube corner meets the three tiles there.
  const LatLon corner = body.DirectionToGeodetic({1, 1, 1});
  EXPECT_EQ(TilesCoveringCap(body, m, {corner, 1e-3}, 4).size(), 3u);
}

TEST(TilesCovering, RejectsBadInput) {
  const Body body;
  const Mapping m;
  EXPECT_THROW(TilesCoveringCap(body, m, {{91, 0}, 1}, 3), std::invalid_argument);
  EXPECT_THROW(TilesCoveringCap(body, m, {{0, 0}, 0}, 3), std::invalid_argument);
  EXPECT_THROW(TilesCoveringCap(body, m, {{0, 0}, 181}, 3), std::invalid_argument);
  EXPECT_THROW(TilesCoveringCap(body, m, {{0, 0}, 1}, 31), std::invalid_argument);
  EXPECT_THROW(TilesCoveringRect(body, m, {10, 5, 0, 1}, 3), std::invalid_argument);
  EXPECT_THROW(TilesCoveringRect(body, m, {0, 1, NAN, 1}, 3), std::invalid_argument);
  EXPECT_THROW(TilesCoveringRect(body, m, {}, 10, 1000), std::length_error);
}

}  // namespace
}  // namespace planet
