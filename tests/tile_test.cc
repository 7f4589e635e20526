#include "planet/tile.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace planet {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<Mapping> EveryMapping() {
  std::vector<Mapping> all;
  for (const auto& info : AllMappingMethods()) all.emplace_back(info.method);
  return all;
}

std::vector<TileKey> AllTiles(int level) {
  std::vector<TileKey> all;
  const std::uint32_t n = 1u << level;
  for (Face f = 0; f < kFaceCount; ++f) {
    for (std::uint32_t y = 0; y < n; ++y) {
      for (std::uint32_t x = 0; x < n; ++x) all.emplace_back(f, level, x, y);
    }
  }
  return all;
}

// Random tiles at `level`, biased towards face edges and corners.
std::vector<TileKey> SampleTiles(int level, int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  const std::uint64_t n = std::uint64_t{1} << level;
  std::vector<TileKey> out;
  for (int i = 0; i < count; ++i) {
    auto coord = [&] {
      switch (rng() % 4) {
        case 0:
          return std::uint64_t{0};
        case 1:
          return n - 1;
        default:
          return rng() % n;
      }
    };
    out.emplace_back(static_cast<Face>(rng() % 6), level, static_cast<std::uint32_t>(coord()),
                     static_cast<std::uint32_t>(coord()));
  }
  return out;
}

double Distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

// Number of corners of `a` that coincide with a corner of `b`.
int SharedCorners(const TileKey& a, const TileKey& b, const Mapping& m) {
  const auto ca = TileCornerDirections(a, m), cb = TileCornerDirections(b, m);
  int shared = 0;
  for (const Vec3& p : ca) {
    for (const Vec3& q : cb) {
      if (Distance(p, q) < 1e-12) ++shared;
    }
  }
  return shared;
}

std::string ErrorOf(auto&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// --- The edge rule (coords.h, step 4) ---------------------------------------

TEST(EdgeRule, PointsOnCubeEdgesAndCornersGoToTheLowestFace) {
  EXPECT_EQ(DirectionToFace({1, 1, 0}), 0);    // faces 0, 2
  EXPECT_EQ(DirectionToFace({1, -1, 0}), 0);   // faces 0, 3
  EXPECT_EQ(DirectionToFace({-1, 1, 0}), 1);   // faces 1, 2
  EXPECT_EQ(DirectionToFace({-1, -1, 0}), 1);  // faces 1, 3
  EXPECT_EQ(DirectionToFace({1, 0, 1}), 0);    // faces 0, 4
  EXPECT_EQ(DirectionToFace({-1, 0, -1}), 1);  // faces 1, 5
  EXPECT_EQ(DirectionToFace({0, 1, 1}), 2);    // faces 2, 4
  EXPECT_EQ(DirectionToFace({0, -1, -1}), 3);  // faces 3, 5
  EXPECT_EQ(DirectionToFace({1, 1, 1}), 0);    // corner 0, 2, 4
  EXPECT_EQ(DirectionToFace({-1, 1, -1}), 1);  // corner 1, 2, 5
  EXPECT_EQ(DirectionToFace({-1, -1, 1}), 1);  // corner 1, 3, 4
  EXPECT_EQ(DirectionToFace({1, -1, -1}), 0);  // corner 0, 3, 5
}

TEST(EdgeRule, BranchFreeFaceUVMatchesTheFaceSwitch) {
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> small(-2, 2);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 20000; ++i) {
    // Small integers give every tie (edges, corners, signed zeros).
    const Vec3 d = i % 2 ? Vec3{double(small(rng)), double(small(rng)), double(small(rng))}
                         : Vec3{normal(rng), normal(rng), normal(rng)};
    if (d.x == 0 && d.y == 0 && d.z == 0) continue;
    const FaceUV<double> a = DirectionToFaceUV(d);
    const FaceUV<double> b = DirectionToFaceUV(DirectionToFace(d), d);
    EXPECT_EQ(a.face, b.face);
    EXPECT_EQ(a.u, b.u);
    EXPECT_EQ(a.v, b.v);
  }
}

TEST(EdgeRule, LatLonOnEdgesAndTheTilesTheyGoTo) {
  const Body sphere = Body::Sphere();
  for (const Mapping& m : EveryMapping()) {
    // lon 45 at the equator is exactly on the edge of faces 0 and 2: face 0,
    // u' = 1, so the last column at every level.
    FaceUV<double> a = LatLonToFaceUV(sphere, m, 0, 45);
    EXPECT_EQ(a.face, 0);
    EXPECT_NEAR(a.u, 1, 1e-15);
    EXPECT_EQ(LocateTile(sphere, m, 0, 45, 5), TileKey(0, 5, 31, 16)) << m.ToString();
    // lon 135: faces 1 and 2 tie, face 1 wins with u' = -1: column 0.
    a = LatLonToFaceUV(sphere, m, 0, 135);
    EXPECT_EQ(a.face, 1);
    EXPECT_NEAR(a.u, -1, 1e-15);
    EXPECT_EQ(LocateTile(sphere, m, 0, 135, 5), TileKey(1, 5, 0, 16));
    // The antimeridian is face 1's centre line; lon 180 and -180 agree.
    EXPECT_EQ(LocateTile(sphere, m, 10, 180, 7), LocateTile(sphere, m, 10, -180, 7));
    // The poles are face centres: tile (2^(L-1), 2^(L-1)) for L >= 1.
    EXPECT_EQ(LocateTile(sphere, m, 90, 33, 3), TileKey(4, 3, 4, 4));
    EXPECT_EQ(LocateTile(sphere, m, -90, 33, 3), TileKey(5, 3, 4, 4));
    EXPECT_EQ(LocateTile(sphere, m, 90, 0, 0), TileKey(4, 0, 0, 0));
  }
  // A cube corner: (1, 1, 1) belongs to face 0, at its top-right tile.
  const FaceUV<double> c = DirectionToFaceUV({1, 1, 1});
  EXPECT_EQ(c.face, 0);
  EXPECT_EQ(FaceUVToTile(c, 4), TileKey(0, 4, 15, 0));
  const FaceUV<double> c2 = DirectionToFaceUV({-1, -1, -1});
  EXPECT_EQ(c2.face, 1);
  EXPECT_EQ(FaceUVToTile(c2, 4), TileKey(1, 4, 15, 15));  // u = 1, v = -1
}

// --- The chain, steps 1 <-> 5 ------------------------------------------------

TEST(Chain, LatLonRoundTripsEveryMappingEverywhere) {
  for (const Body& body : {Body(), Body::Sphere(), Body::Mars()}) {
    for (const Mapping& m : EveryMapping()) {
      double worst = 0;
      for (int i = 0; i <= 180; ++i) {
        const double lat = -90 + i;
        for (int j = 0; j <= 144; ++j) {
          const double lon = -180 + 2.5 * j;
          const FaceUV<double> a = LatLonToFaceUV(body, m, lat, lon);
          ASSERT_LE(std::fabs(a.u), 1.0);
          ASSERT_LE(std::fabs(a.v), 1.0);
          const LatLon g = FaceUVToLatLon(body, m, a);
          worst = std::max(worst, std::fabs(g.lat - lat));
          if (std::fabs(lat) < 90) {
            double dlon = std::fabs(g.lon - WrapLongitude(lon));
            dlon = std::min(dlon, 360 - dlon);
            worst = std::max(worst, dlon);
          }
        }
      }
      // Random places, and places within 1e-7 degrees of cube edges and
      // corners (lon = 45 + 90 k, lat = +-35.26 there).
      std::mt19937_64 rng(11);
      std::uniform_real_distribution<double> unit(-1, 1);
      for (int i = 0; i < 4000; ++i) {
        double lat = std::asin(unit(rng)) * 180 / kPi, lon = 180 * unit(rng);
        if (i % 2) {
          lon = 45 + 90 * std::floor(2 * unit(rng)) + 1e-7 * unit(rng);
          const LatLon corner = body.DirectionToGeodetic({1, 1, 1});
          lat = (i % 4 == 1 ? corner.lat : -corner.lat) + 1e-7 * unit(rng);
        }
        const LatLon g = FaceUVToLatLon(body, m, LatLonToFaceUV(body, m, lat, lon));
        double dlon = std::fabs(g.lon - WrapLongitude(lon));
        dlon = std::min(dlon, 360 - dlon);
        worst = std::max({worst, std::fabs(g.lat - lat), dlon});
      }
      EXPECT_LE(worst, 1e-9) << m.ToString() << " on " << body.ToString();
    }
  }
}

TEST(Chain, RejectsBadLatitudesAndLevels) {
  const Body body;
  const Mapping m;
  EXPECT_EQ(ErrorOf([&] { LocateTile(body, m, 90.5, 0, 3); }),
            "latitude 90.5 is outside [-90, 90] degrees");
  EXPECT_EQ(ErrorOf([&] { LocateTile(body, m, NAN, 0, 3); }),
            "latitude nan is outside [-90, 90] degrees");
  EXPECT_EQ(ErrorOf([&] { LocateTile(body, m, 0, INFINITY, 3); }), "longitude inf is not finite");
  EXPECT_EQ(ErrorOf([&] { LocateTile(body, m, 0, 0, 31); }), "level 31 is out of range 0..30");
  EXPECT_EQ(ErrorOf([&] { LocateTile(body, m, 0, 0, -1); }), "level -1 is out of range 0..30");
  EXPECT_EQ(LocateTile(body, m, 12, 1e6, 9), LocateTile(body, m, 12, WrapLongitude(1e6), 9));
}

TEST(Chain, PointsMapToTheTileThatContainsThem) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> z(-1, 1), lon(-180, 180);
  const Body body;
  for (const Mapping& m : EveryMapping()) {
    for (int i = 0; i < 300; ++i) {
      const double lat = std::asin(z(rng)) * 180 / kPi, lo = lon(rng);
      const int level = static_cast<int>(rng() % 31);
      const TileKey t = LocateTile(body, m, lat, lo, level);
      const FaceUV<double> a = LatLonToFaceUV(body, m, lat, lo);
      const TileUVBounds b = GetTileUVBounds(t);
      EXPECT_EQ(b.face, a.face);
      EXPECT_GE(a.u, b.u_min);
      EXPECT_LE(a.u, b.u_max);
      EXPECT_GE(a.v, b.v_min);
      EXPECT_LE(a.v, b.v_max);
      // Its centre maps back into it, and its parent holds the point too.
      const LatLon c = TileCenter(body, m, t);
      EXPECT_EQ(LocateTile(body, m, c.lat, c.lon, level), t);
      if (level > 0) {
        EXPECT_EQ(LocateTile(body, m, lat, lo, level - 1), t.parent());
      }
    }
  }
}

// LocateTile evaluates tangent, logistic and tanh with fast approximations
// and falls back to the exact mapping near tile edges (fast_sigmoid.h); it
// must give exactly the tile of the exact chain, FaceUVToTile of
// LatLonToFaceUV, for every method. Places at tile edges (within 0 to 1e-9
// of one in u' or v', both sides, on either side of the fast path's
// tolerance 2^-40 = 9.1e-13), at face edges and corners, on the benchmark's
// 2^-24 lattice of longitudes (where tangent(1)'s u' = lon / 45 falls exactly
// on tile edges), and at random.
TEST(Chain, LocateTileIsTheExactChainsTileAtTileEdges) {
  std::vector<Mapping> mappings = EveryMapping();
  for (double c : {1.1823, 0.01, 50.0}) mappings.emplace_back(MappingMethod::kTangent, c);
  for (double c : {0.01, 5.0, 40.0}) mappings.emplace_back(MappingMethod::kLogistic, c);
  for (double c : {0.01, 3.0, 20.0}) mappings.emplace_back(MappingMethod::kTanh, c);
  const double offsets[] = {0,        1e-16,  -1e-16,  3e-16,    -3e-16, 1e-15,  -1e-15,
                            1e-14,    -1e-14, 4.5e-13, -4.5e-13, 9e-13,  -9e-13, 1.9e-12,
                            -1.9e-12, 1e-11,  -1e-11,  1e-9,     -1e-9};
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> unit(-1, 1);
  int checked = 0;
  for (const Body& body : {Body(), Body::Sphere()}) {
    for (const Mapping& m : mappings) {
      int mismatches = 0;
      auto check = [&](double lat, double lon, int level) {
        const TileKey exact = FaceUVToTile(LatLonToFaceUV(body, m, lat, lon), level);
        const TileKey fast = LocateTile(body, m, lat, lon, level);
        ++checked;
        if (fast != exact && ++mismatches <= 3) {
          ADD_FAILURE() << m.ToString() << " on " << body.ToString() << " at " << lat << ", " << lon
                        << " level " << level << ": " << fast.ToString() << " vs exact "
                        << exact.ToString();
        }
      };
      for (int level : {0, 1, 3, 7, 12, 17, 24, 30}) {
        const std::uint64_t n = std::uint64_t{1} << level;
        for (int i = 0; i < 60; ++i) {
          const Face face = static_cast<Face>(rng() % kFaceCount);
          // A tile edge in u' (or v', or both: a tile corner), face edges included.
          const double edge = SToU(static_cast<double>(rng() % (n + 1)) / static_cast<double>(n));
          const double edge2 = SToU(static_cast<double>(rng() % (n + 1)) / static_cast<double>(n));
          for (double d : offsets) {
            const double along = unit(rng);
            const double e = std::clamp(edge + d, -1.0, 1.0);
            FaceUV<double> p = {face, e, along};
            if (i % 3 == 1) p = {face, along, e};
            if (i % 3 == 2) p = {face, e, std::clamp(edge2 - d, -1.0, 1.0)};
            const LatLon g = FaceUVToLatLon(body, m, p);
            check(g.lat, g.lon, level);
          }
        }
        for (int i = 0; i < 100; ++i) {
          const double lon = 360.0 * static_cast<double>(rng() >> 40) / (1 << 24) - 180;
          const double lat = std::asin(unit(rng)) * 180 / kPi;
          check(lat, lon, level);
          check(std::asin(unit(rng)) * 180 / kPi, 180 * unit(rng), level);
        }
      }
      EXPECT_EQ(mismatches, 0) << m.ToString() << " on " << body.ToString();
    }
  }
  EXPECT_GT(checked, 300000);
}

TEST(Chain, PixelPositionFollowsStepEight) {
  const Body body;
  const Mapping m(MappingMethod::kQsc);
  const TileKey t(2, 9, 300, 17);
  const LatLon c = TileCenter(body, m, t);
  const PixelLocation p = LocatePixel(body, m, c.lat, c.lon, 9, {256, 1});
  EXPECT_EQ(p.tile, t);
  EXPECT_NEAR(p.px, 129, 1e-6);
  EXPECT_NEAR(p.py, 129, 1e-6);
  // Corners of the interior: top-left is (B, B).
  const auto corners = TileCorners(body, m, t);
  const LatLon inside{corners[0].lat - 1e-9, corners[0].lon + 1e-9};
  const PixelLocation q = LocatePixel(body, m, inside.lat, inside.lon, 9, {512, 4});
  EXPECT_EQ(q.tile, t);
  EXPECT_NEAR(q.px, 4, 1e-3);
  EXPECT_NEAR(q.py, 4, 1e-3);
  EXPECT_THROW(LocatePixel(body, m, 0, 0, 3, {0, 1}), std::invalid_argument);
  EXPECT_THROW(LocatePixel(body, m, 0, 0, 3, {256, -1}), std::invalid_argument);
}

// --- Keys, ids and text -----------------------------------------------------

TEST(TileKey, ValidatesAndParses) {
  EXPECT_EQ(TileKey::Parse("3/12/4000/17"), TileKey(3, 12, 4000, 17));
  EXPECT_EQ(TileKey(3, 12, 4000, 17).ToString(), "3/12/4000/17");
  EXPECT_EQ(ErrorOf([] { TileKey::Parse("3/12/4000"); }),
            "malformed tile key '3/12/4000': expected F/L/X/Y (face/level/x/y, non-negative "
            "integers)");
  for (const char* bad : {"", "a/b/c/d", "1/2/3/4/5", "1/2/-1/0", "1/2/ 1/0", "+1/2/1/0", "1//1/0",
                          "1/2/1/0/", "99999999999999999999/0/0/0"}) {
    EXPECT_EQ(ErrorOf([&] { TileKey::Parse(bad); }),
              "malformed tile key '" + std::string(bad) +
                  "': expected F/L/X/Y (face/level/x/y, non-negative integers)");
  }
  EXPECT_EQ(ErrorOf([] { TileKey::Parse("6/0/0/0"); }),
            "tile key '6/0/0/0': face 6 is out of range 0..5");
  EXPECT_EQ(ErrorOf([] { TileKey::Parse("0/31/0/0"); }),
            "tile key '0/31/0/0': level 31 is out of range 0..30");
  EXPECT_EQ(ErrorOf([] { TileKey::Parse("0/2/4/0"); }),
            "tile key '0/2/4/0': x 4 is out of range 0..3 at level 2");
  EXPECT_EQ(ErrorOf([] { TileKey::Parse("0/2/0/9"); }),
            "tile key '0/2/0/9': y 9 is out of range 0..3 at level 2");
  EXPECT_EQ(ErrorOf([] { TileKey(0, 1, 0, 2); }), "TileKey: y 2 is out of range 0..1 at level 1");
  EXPECT_EQ(ErrorOf([] { TileKey(-1, 1, 0, 0); }), "TileKey: face -1 is out of range 0..5");
  EXPECT_EQ(TileKey::Parse("5/30/1073741823/0"), TileKey(5, 30, (1u << 30) - 1, 0));
}

// Ids are stored (archives key tiles by id): these must never change. The
// first is the README's example; the others were computed by the earlier
// bit-parallel encoder.
TEST(TileKey, IdsAreStable) {
  struct Known {
    Face face;
    int level;
    std::uint32_t x, y;
    std::uint64_t id;
  };
  const Known known[] = {
      {4, 12, 2319u, 3982u, 0x92c8153000000000ull},
      {0, 24, 12345678u, 7654321u, 0x1a1c0dcc9beaf000ull},
      {5, 30, 1073741823u, 0u, 0xbfffffffffffffffull},
      {3, 17, 99999u, 131071u, 0x74ab4cb554000000ull},
      {1, 1, 1u, 0u, 0x3c00000000000000ull},
      {2, 29, 268435455u, 1u, 0x42aaaaaaaaaaaab4ull},
      {1, 5, 17u, 30u, 0x32bc000000000000ull},
      {2, 23, 4194303u, 8388607u, 0x4d55555555554000ull},
  };
  for (const Known& k : known) {
    const TileKey t(k.face, k.level, k.x, k.y);
    EXPECT_EQ(t.id(), k.id) << t.ToString();
    EXPECT_EQ(TileKey::FromId(k.id), t);
  }
}

TEST(TileKey, IdLayout) {
  for (Face f = 0; f < kFaceCount; ++f) {
    EXPECT_EQ(TileKey(f, 0, 0, 0).id(), (std::uint64_t(f) << 61) | (std::uint64_t{1} << 60));
  }
  for (const TileKey& t : SampleTiles(30, 200, 1)) {
    EXPECT_EQ(t.id() & 1, 1u);
    EXPECT_EQ(t.id() >> 61, static_cast<std::uint64_t>(t.face()));
  }
  for (int level = 0; level <= 30; ++level) {
    for (const TileKey& t : SampleTiles(level, 50, level)) {
      EXPECT_EQ(std::countr_zero(t.id()), 2 * (30 - level));
      EXPECT_EQ(TileKey::FromId(t.id()), t);
      EXPECT_TRUE(TileKey::IsValidId(t.id()));
      EXPECT_LE(t.id_range_min(), t.id());
      EXPECT_GE(t.id_range_max(), t.id());
    }
  }
  EXPECT_FALSE(TileKey::IsValidId(0));
  EXPECT_FALSE(TileKey::IsValidId(std::uint64_t{6} << 61 | 1));
  EXPECT_FALSE(TileKey::IsValidId(2));  // sentinel at an odd bit
  EXPECT_THROW(TileKey::FromId(2), std::invalid_argument);
}

TEST(TileKey, IdsAreUniqueAcrossLevelsAndRangesNest) {
  std::set<std::uint64_t> ids;
  for (int level = 0; level <= 4; ++level) {
    for (const TileKey& t : AllTiles(level)) {
      EXPECT_TRUE(ids.insert(t.id()).second) << t.ToString();
      EXPECT_EQ(TileKey::FromId(t.id()), t);
      for (int up = 0; up <= level; ++up) {
        const TileKey a = t.parent(up);
        EXPECT_TRUE(a.Contains(t));
        EXPECT_GE(t.id(), a.id_range_min());
        EXPECT_LE(t.id(), a.id_range_max());
      }
    }
  }
  // Ranges of different tiles of one level are disjoint.
  const std::vector<TileKey> l3 = AllTiles(3);
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  for (const TileKey& t : l3) ranges.emplace_back(t.id_range_min(), t.id_range_max());
  std::sort(ranges.begin(), ranges.end());
  for (std::size_t i = 1; i < ranges.size(); ++i) {
    EXPECT_EQ(ranges[i].first, ranges[i - 1].second + 2);  // ids are odd at the leaves
  }
}

TEST(TileKey, ParentChildRoundTrips) {
  for (int level = 0; level < 30; ++level) {
    for (const TileKey& t : SampleTiles(level, 30, 100 + level)) {
      const auto kids = t.children();
      std::set<std::pair<std::uint32_t, std::uint32_t>> cells;
      for (int k = 0; k < 4; ++k) {
        EXPECT_EQ(kids[k], t.child(k));
        EXPECT_EQ(kids[k].parent(), t);
        EXPECT_EQ(kids[k].level(), level + 1);
        EXPECT_TRUE(t.Contains(kids[k]));
        EXPECT_FALSE(kids[k].Contains(t));
        if (k > 0) {
          EXPECT_LT(kids[k - 1].id(), kids[k].id());
        }
        cells.insert({kids[k].x(), kids[k].y()});
      }
      EXPECT_EQ(cells.size(), 4u);
      for (const auto& [x, y] : cells) {
        EXPECT_EQ(x >> 1, t.x());
        EXPECT_EQ(y >> 1, t.y());
      }
    }
  }
  EXPECT_THROW(TileKey().parent(), std::logic_error);
  EXPECT_THROW(TileKey(0, 30, 0, 0).child(0), std::logic_error);
  EXPECT_THROW(TileKey().child(4), std::invalid_argument);
  EXPECT_THROW(TileKey(0, 3, 0, 0).parent(4), std::invalid_argument);
}

// Consecutive ids on one face are edge neighbours; every face's curve runs
// from its top-left to its top-right tile, and jumps between faces.
TEST(TileKey, IdsFollowAHilbertCurve) {
  for (int level = 1; level <= 6; ++level) {
    std::vector<TileKey> tiles = AllTiles(level);
    std::sort(tiles.begin(), tiles.end());
    const std::uint32_t n = 1u << level;
    int jumps = 0;
    for (std::size_t i = 1; i < tiles.size(); ++i) {
      const TileKey& a = tiles[i - 1];
      const TileKey& b = tiles[i];
      if (a.face() != b.face()) {
        ++jumps;
        EXPECT_EQ(a.face() + 1, b.face());
        EXPECT_EQ(a, TileKey(a.face(), level, n - 1, 0));
        EXPECT_EQ(b, TileKey(b.face(), level, 0, 0));
        continue;
      }
      const auto e = a.EdgeNeighbors();
      EXPECT_NE(std::find(e.begin(), e.end(), b), e.end())
          << a.ToString() << " then " << b.ToString();
    }
    EXPECT_EQ(jumps, 5);
  }
  // Deep levels: the successor id of a tile is an edge neighbour.
  for (const TileKey& t : SampleTiles(24, 300, 5)) {
    const std::uint64_t next = t.id() + 2 * (t.id() & (~t.id() + 1));
    if (!TileKey::IsValidId(next) || TileKey::FromId(next).face() != t.face()) continue;
    const auto e = t.EdgeNeighbors();
    EXPECT_NE(std::find(e.begin(), e.end(), TileKey::FromId(next)), e.end()) << t.ToString();
  }
}

// --- Neighbours -------------------------------------------------------------

void CheckNeighbours(const TileKey& t, const Mapping& m) {
  const TileEdge edges[4] = {TileEdge::kLeft, TileEdge::kRight, TileEdge::kTop, TileEdge::kBottom};
  for (TileEdge e : edges) {
    const TileKey n = t.EdgeNeighbor(e);
    EXPECT_EQ(n.level(), t.level());
    EXPECT_NE(n, t);
    const auto back = n.EdgeNeighbors();
    EXPECT_NE(std::find(back.begin(), back.end(), t), back.end())
        << t.ToString() << " -> " << n.ToString();
    EXPECT_EQ(SharedCorners(t, n, m), 2) << t.ToString() << " / " << n.ToString();
  }
  const TileCorner corners[4] = {TileCorner::kTopLeft, TileCorner::kTopRight,
                                 TileCorner::kBottomRight, TileCorner::kBottomLeft};
  int missing = 0;
  for (int i = 0; i < 4; ++i) {
    const std::optional<TileKey> n = t.CornerNeighbor(corners[i]);
    if (!n) {
      ++missing;
      continue;
    }
    // It shares just the one corner, and this tile is its corner neighbour.
    EXPECT_EQ(SharedCorners(t, *n, m), 1) << t.ToString() << " / " << n->ToString();
    const Vec3 c = TileCornerDirections(t, m)[i];
    const auto nc = TileCornerDirections(*n, m);
    EXPECT_TRUE(
        std::any_of(nc.begin(), nc.end(), [&](const Vec3& q) { return Distance(c, q) < 1e-12; }));
    bool found = false;
    for (TileCorner k : corners) found = found || n->CornerNeighbor(k) == t;
    EXPECT_TRUE(found) << t.ToString() << " -> " << n->ToString();
  }
  const std::uint32_t last = t.tiles_per_side() - 1;
  const int cube_corners = t.level() == 0                                                     ? 4
                           : ((t.x() == 0 || t.x() == last) && (t.y() == 0 || t.y() == last)) ? 1
                                                                                              : 0;
  EXPECT_EQ(missing, cube_corners) << t.ToString();
  EXPECT_EQ(t.AllNeighbors().size(), t.level() == 0 ? 4u : 8u - cube_corners);
}

TEST(TileKey, NeighboursAreSymmetricAndShareEdgesExhaustively) {
  const Mapping m;
  for (int level = 0; level <= 4; ++level) {
    for (const TileKey& t : AllTiles(level)) CheckNeighbours(t, m);
  }
}

TEST(TileKey, NeighboursShareEdgesForEveryMappingAndDeepLevels) {
  for (const Mapping& m : EveryMapping()) {
    for (const TileKey& t : SampleTiles(2, 40, 3)) CheckNeighbours(t, m);
    for (const TileKey& t : SampleTiles(16, 40, 4)) CheckNeighbours(t, m);
  }
  // At level 30 corners are ~1e-9 apart: only the symmetry is checked.
  for (const TileKey& t : SampleTiles(30, 500, 9)) {
    for (const TileKey& n : t.EdgeNeighbors()) {
      const auto back = n.EdgeNeighbors();
      EXPECT_NE(std::find(back.begin(), back.end(), t), back.end()) << t.ToString();
    }
  }
}

TEST(TileKey, NeighboursAcrossCubeEdges) {
  // Face 0's top edge is face 4's bottom edge, same u.
  EXPECT_EQ(TileKey(0, 2, 1, 0).EdgeNeighbor(TileEdge::kTop), TileKey(4, 2, 1, 3));
  EXPECT_EQ(TileKey(4, 2, 1, 3).EdgeNeighbor(TileEdge::kBottom), TileKey(0, 2, 1, 0));
  // Face 0's bottom edge is face 5's top edge, same u.
  EXPECT_EQ(TileKey(0, 2, 2, 3).EdgeNeighbor(TileEdge::kBottom), TileKey(5, 2, 2, 0));
  // Going east along the equator: 0 -> 2 -> 1 -> 3 -> 0.
  EXPECT_EQ(TileKey(0, 2, 3, 1).EdgeNeighbor(TileEdge::kRight), TileKey(2, 2, 0, 1));
  EXPECT_EQ(TileKey(2, 2, 3, 1).EdgeNeighbor(TileEdge::kRight), TileKey(1, 2, 0, 1));
  EXPECT_EQ(TileKey(1, 2, 3, 1).EdgeNeighbor(TileEdge::kRight), TileKey(3, 2, 0, 1));
  EXPECT_EQ(TileKey(3, 2, 3, 1).EdgeNeighbor(TileEdge::kRight), TileKey(0, 2, 0, 1));
  // Level 0: the four faces around face 0.
  const auto n0 = TileKey(0, 0, 0, 0).EdgeNeighbors();
  EXPECT_EQ(n0[0].face(), 3);
  EXPECT_EQ(n0[1].face(), 2);
  EXPECT_EQ(n0[2].face(), 4);
  EXPECT_EQ(n0[3].face(), 5);
  EXPECT_FALSE(TileKey(0, 0, 0, 0).CornerNeighbor(TileCorner::kTopLeft));
  EXPECT_FALSE(TileKey(0, 5, 31, 0).CornerNeighbor(TileCorner::kTopRight));
  EXPECT_TRUE(TileKey(0, 5, 31, 0).CornerNeighbor(TileCorner::kBottomRight));
}

// --- Areas ------------------------------------------------------------------

// Solid angle of the gnomonic rectangle [u0, u1] x [v0, v1] at distance 1.
double GnomonicSolidAngle(double u0, double u1, double v0, double v1) {
  auto f = [](double u, double v) { return std::atan(u * v / std::sqrt(1 + u * u + v * v)); };
  return f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0);
}

TEST(TileArea, MatchesClosedFormsOnTheSphere) {
  const Body unit = Body::Sphere(1);
  const Mapping gnomonic(MappingMethod::kGnomonic), qsc(MappingMethod::kQsc);
  for (int level = 0; level <= 12; level += 3) {
    for (const TileKey& t : SampleTiles(level, 20, 40 + level)) {
      const TileUVBounds b = GetTileUVBounds(t);
      const double exact = GnomonicSolidAngle(b.u_min, b.u_max, b.v_min, b.v_max);
      // The closed form loses ~1e-16 absolute to cancellation.
      EXPECT_NEAR(TileArea(unit, gnomonic, t) / exact, 1, 1e-12 + 1e-15 / exact) << t.ToString();
      // QSC is equal-area.
      const double equal = 4 * kPi / (6 * std::pow(4.0, level));
      EXPECT_NEAR(TileArea(unit, qsc, t) / equal, 1, 1e-10) << t.ToString();
    }
  }
}

TEST(TileArea, AgreesWithGeodesicPolygonOnWgs84) {
  const Body body;
  const Mapping gnomonic(MappingMethod::kGnomonic);  // gnomonic tile edges are great circles in direction space
  for (const TileKey& t : SampleTiles(6, 10, 77)) {
    // Densify the edges: close points make geodesics follow the curves.
    std::vector<LatLon> ring;
    const TileUVBounds b = GetTileUVBounds(t);
    const int k = 64;
    for (int i = 0; i < k; ++i)
      ring.push_back(FaceUVToLatLon(body, gnomonic,
                                    {t.face(), b.u_min + (b.u_max - b.u_min) * i / k, b.v_max}));
    for (int i = 0; i < k; ++i)
      ring.push_back(FaceUVToLatLon(body, gnomonic,
                                    {t.face(), b.u_max, b.v_max - (b.v_max - b.v_min) * i / k}));
    for (int i = 0; i < k; ++i)
      ring.push_back(FaceUVToLatLon(body, gnomonic,
                                    {t.face(), b.u_max - (b.u_max - b.u_min) * i / k, b.v_min}));
    for (int i = 0; i < k; ++i)
      ring.push_back(FaceUVToLatLon(body, gnomonic,
                                    {t.face(), b.u_min, b.v_min + (b.v_max - b.v_min) * i / k}));
    const double polygon = body.GeodesicPolygonArea(ring);
    EXPECT_NEAR(TileArea(body, gnomonic, t) / polygon, 1, 1e-6) << t.ToString();
  }
}

TEST(TileArea, TilesOfEveryLevelCoverTheBodyOnce) {
  for (const Body& body : {Body(), Body::Sphere()}) {
    for (const Mapping& m : EveryMapping()) {
      for (int level = 0; level <= 3; ++level) {
        double sum = 0;
        for (const TileKey& t : AllTiles(level)) sum += TileArea(body, m, t);
        EXPECT_NEAR(sum / body.SurfaceArea(), 1, 1e-10)
            << m.ToString() << " level " << level << " " << body.ToString();
      }
    }
    for (MappingMethod method : {MappingMethod::kGnomonic, MappingMethod::kQsc,
                                 MappingMethod::kAlgebraic, MappingMethod::kNowell}) {
      const Mapping m(method);
      const bool main_methods = method == MappingMethod::kGnomonic || method == MappingMethod::kQsc;
      // One level less under the sanitizers (a quarter of the tiles).
#ifdef PLANET_TEST_SANITIZED
      const int deepest = main_methods ? 5 : 4;
#else
      const int deepest = main_methods ? 6 : 5;
#endif
      for (int level = 4; level <= deepest; ++level) {
        double sum = 0;
        for (const TileKey& t : AllTiles(level)) sum += TileArea(body, m, t);
        EXPECT_NEAR(sum / body.SurfaceArea(), 1, 1e-10) << m.ToString() << " level " << level;
      }
    }
  }
}

// Deep levels: the four children sum to the parent.
TEST(TileArea, ChildrenSumToParentAtDeepLevels) {
  const Body body;
  for (const Mapping& m : EveryMapping()) {
    for (const TileKey& t : SampleTiles(20, 10, 11)) {
      double sum = 0;
      for (const TileKey& c : t.children()) sum += TileArea(body, m, c);
      EXPECT_NEAR(sum / TileArea(body, m, t), 1, 1e-9) << m.ToString() << " " << t.ToString();
    }
  }
}

TEST(TileGeometry, CornersAreInImageOrder) {
  const Body body;
  const Mapping m(MappingMethod::kGnomonic);  // tile edges of face 0 along meridians
  // An equatorial tile of face 0: top-left is north-west.
  const auto c = TileCorners(body, m, TileKey(0, 3, 4, 3));
  EXPECT_GT(c[0].lat, c[3].lat);  // top above bottom
  EXPECT_LT(c[0].lon, c[1].lon);  // left west of right
  EXPECT_NEAR(c[0].lon, c[3].lon, 1e-12);
  EXPECT_NEAR(c[1].lon, c[2].lon, 1e-12);
  EXPECT_NEAR(c[3].lat, 0, 1e-12);
  EXPECT_NEAR(c[3].lon, 0, 1e-12);
  const LatLon centre = TileCenter(body, m, TileKey(0, 0, 0, 0));
  EXPECT_EQ(centre.lat, 0);
  EXPECT_EQ(centre.lon, 0);
}

}  // namespace
}  // namespace planet
