// Coverings: the tiles of a level that meet a lat/lon rectangle or a cap.
//
// A tile and a region (both closed, connected, simply connected pieces of
// the sphere of directions) meet iff the region has a point inside the tile
// or the tile's boundary meets the region. The first is one LocateTile; the
// second is a search along each of the tile's four edges (the images of
// straight (u', v') segments) for the smallest "excess" of the region, a
// continuous function that is <= 0 exactly on the region and grows like the
// angular distance (degrees) outside it. The descent from level 0 skips
// every tile that does not meet the region, and takes all descendants of a
// tile lying wholly inside it.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "angles.h"
#include "planet/tile.h"

namespace planet {
namespace {

// Excess below which a tile counts as meeting the region, degrees.
constexpr double kTolerance = 1e-9;

class Region {
 public:
  virtual ~Region() = default;
  // <= 0 on the region, > 0 outside, continuous, about the angular distance
  // (degrees) near the region's boundary.
  virtual double Excess(const Vec3& d) const = 0;
  // Some point of the region.
  virtual Vec3 InteriorPoint() const = 0;
  // One point in each connected component of the region's complement.
  virtual std::vector<Vec3> ComplementPoints() const = 0;
};

double AngleDegrees(const Vec3& a, const Vec3& b) {
  const double cx = a.y * b.z - a.z * b.y, cy = a.z * b.x - a.x * b.z, cz = a.x * b.y - a.y * b.x;
  return detail::Atan2Degrees(std::sqrt(cx * cx + cy * cy + cz * cz),
                              a.x * b.x + a.y * b.y + a.z * b.z);
}

class CapRegion final : public Region {
 public:
  CapRegion(const Body& body, const SphericalCap& cap)
      : center_(body.GeodeticToDirection(cap.center.lat, cap.center.lon)), radius_(cap.radius) {}
  double Excess(const Vec3& d) const override { return AngleDegrees(d, center_) - radius_; }
  Vec3 InteriorPoint() const override { return center_; }
  std::vector<Vec3> ComplementPoints() const override {
    if (radius_ >= 180) return {};
    return {{-center_.x, -center_.y, -center_.z}};
  }

 private:
  Vec3 center_;
  double radius_;
};

class RectRegion final : public Region {
 public:
  RectRegion(const Body& body, const LatLonRect& r) : body_(body), rect_(r) {
    width_ = r.lon_max - r.lon_min;
    if (width_ < 0) width_ += 360;
    if (r.lon_min == -180 && r.lon_max == 180) width_ = 360;
  }
  double Excess(const Vec3& d) const override {
    const LatLon g = body_.DirectionToGeodetic(d);
    const double lat_excess = std::max(rect_.lat_min - g.lat, g.lat - rect_.lat_max);
    double lon_excess = 0;
    if (width_ < 360) {
      // Eastward offset from lon_min in [0, 360); inside when <= width.
      double east = g.lon - rect_.lon_min;
      if (east < 0) east += 360;
      if (east >= 360) east -= 360;
      if (east > width_) lon_excess = std::min(east - width_, 360 - east);
      // Meridians converge: scale to a distance, which vanishes at the poles.
      lon_excess *= std::cos(g.lat * detail::kDegree);
    }
    return std::max(lat_excess, lon_excess);
  }
  Vec3 InteriorPoint() const override {
    return body_.GeodeticToDirection(0.5 * (rect_.lat_min + rect_.lat_max),
                                     rect_.lon_min + 0.5 * width_);
  }
  std::vector<Vec3> ComplementPoints() const override {
    std::vector<Vec3> points;
    if (width_ < 360) {
      // The complement is connected: it holds the middle of the gap.
      points.push_back(body_.GeodeticToDirection(0, rect_.lon_max + 0.5 * (360 - width_)));
      return points;
    }
    if (rect_.lat_max < 90) points.push_back({0, 0, 1});
    if (rect_.lat_min > -90) points.push_back({0, 0, -1});
    return points;
  }

 private:
  const Body& body_;
  LatLonRect rect_;
  double width_;
};

struct Search {
  const Body& body;
  const Mapping& mapping;
  const Region& region;
  int level;
  std::size_t max_tiles;
  std::vector<TileKey> out;
};

Vec3 DirectionAt(const Mapping& mapping, Face face, double up, double vp) {
  const UV<double> s = mapping.Inverse(up, vp);
  return FaceUVToDirectionUnnormalized(face, s.u, s.v);
}

// Whether sign * excess comes down to kTolerance somewhere on the tile's
// boundary (sign = +1: the boundary meets the region; sign = -1: it leaves
// the region). Each edge is sampled; the interval between two samples is
// searched for its minimum (golden section; the intervals are short enough
// for the excess to be unimodal there) unless the excess there cannot reach
// the tolerance: it changes by at most kLipschitz degrees per degree
// moved (1 for a cap; for a rectangle the latitude term changes by at most
// (a/b)^2 <= 1.5625 per degree, and the longitude term lon_out cos(lat) by at
// most 1 + (pi/180) 180 (a/b)^2 < 6), and the curve between samples is at
// most kCurveFactor times longer than the angle between them.
bool BoundaryReaches(const Search& s, const TileKey& tile, double sign) {
  constexpr int kSamples = 16;
  constexpr int kIterations = 40;
  constexpr double kLipschitz = 6;
  constexpr double kCurveFactor = 1.5;
  const TileUVBounds b = GetTileUVBounds(tile);
  const UV<double> corners[5] = {{b.u_min, b.v_max},
                                 {b.u_max, b.v_max},
                                 {b.u_max, b.v_min},
                                 {b.u_min, b.v_min},
                                 {b.u_min, b.v_max}};
  for (int e = 0; e < 4; ++e) {
    const UV<double> p0 = corners[e], p1 = corners[e + 1];
    auto direction = [&](double t) {
      return DirectionAt(s.mapping, tile.face(), p0.u + t * (p1.u - p0.u),
                         p0.v + t * (p1.v - p0.v));
    };
    auto f = [&](double t) { return sign * s.region.Excess(direction(t)); };
    double values[kSamples + 1];
    Vec3 points[kSamples + 1];
    for (int i = 0; i <= kSamples; ++i) {
      points[i] = direction(static_cast<double>(i) / kSamples);
      values[i] = sign * s.region.Excess(points[i]);
      if (values[i] <= kTolerance) return true;
    }
    for (int i = 0; i < kSamples; ++i) {
      // Lower bound of the excess between samples i and i + 1: it falls by
      // at most kLipschitz per degree from either end.
      const double reach = kLipschitz * kCurveFactor * AngleDegrees(points[i], points[i + 1]);
      if (0.5 * (values[i] + values[i + 1] - reach) > kTolerance) continue;
      double lo = i / double(kSamples), hi = (i + 1) / double(kSamples);
      constexpr double kPhi = 0.6180339887498949;
      double x1 = hi - kPhi * (hi - lo), x2 = lo + kPhi * (hi - lo);
      double f1 = f(x1), f2 = f(x2);
      for (int it = 0; it < kIterations; ++it) {
        if (std::min(f1, f2) <= kTolerance) return true;
        if (f1 <= f2) {
          hi = x2;
          x2 = x1;
          f2 = f1;
          x1 = hi - kPhi * (hi - lo);
          f1 = f(x1);
        } else {
          lo = x1;
          x1 = x2;
          f1 = f2;
          x2 = lo + kPhi * (hi - lo);
          f2 = f(x2);
        }
      }
      if (std::min(f1, f2) <= kTolerance) return true;
    }
  }
  return false;
}

bool ContainsDirection(const Search& s, const TileKey& tile, const Vec3& d) {
  const FaceUV<double> st = DirectionToFaceUV(d);
  const UV<double> a = s.mapping.Forward(st.u, st.v);
  return FaceUVToTile({st.face, a.u, a.v}, tile.level()) == tile;
}

bool Meets(const Search& s, const TileKey& tile) {
  return ContainsDirection(s, tile, s.region.InteriorPoint()) || BoundaryReaches(s, tile, 1);
}

// Whether the tile lies inside the region: its boundary does, and no
// component of the complement lies inside it.
bool Inside(const Search& s, const TileKey& tile) {
  // -excess <= kTolerance somewhere: the boundary leaves the region.
  if (BoundaryReaches(s, tile, -1)) return false;
  for (const Vec3& p : s.region.ComplementPoints()) {
    if (ContainsDirection(s, tile, p)) return false;
  }
  return true;
}

void Reserve(Search& s, std::uint64_t count) {
  if (count > s.max_tiles - s.out.size()) {
    throw std::length_error("covering needs more than " + std::to_string(s.max_tiles) +
                            " tiles at level " + std::to_string(s.level));
  }
}

void Visit(Search& s, const TileKey& tile) {
  if (!Meets(s, tile)) return;
  if (tile.level() == s.level) {
    Reserve(s, 1);
    s.out.push_back(tile);
    return;
  }
  if (Inside(s, tile)) {
    const int shift = s.level - tile.level();
    const std::uint64_t count = std::uint64_t{1} << (2 * shift);
    Reserve(s, count);
    const std::uint32_t x0 = tile.x() << shift, y0 = tile.y() << shift;
    const std::uint32_t side = std::uint32_t{1} << shift;
    for (std::uint32_t y = 0; y < side; ++y) {
      for (std::uint32_t x = 0; x < side; ++x) {
        s.out.push_back(TileKey(tile.face(), s.level, x0 + x, y0 + y));
      }
    }
    return;
  }
  for (const TileKey& c : tile.children()) Visit(s, c);
}

std::vector<TileKey> Cover(const Body& body, const Mapping& mapping, const Region& region,
                           int level, std::size_t max_tiles) {
  if (level < 0 || level > TileKey::kMaxLevel) {
    throw std::invalid_argument("level " + std::to_string(level) + " is out of range 0.." +
                                std::to_string(TileKey::kMaxLevel));
  }
  Search s{body, mapping, region, level, max_tiles, {}};
  for (Face f = 0; f < kFaceCount; ++f) Visit(s, TileKey(f, 0, 0, 0));
  std::sort(s.out.begin(), s.out.end());
  return s.out;
}

void CheckLatitude(double lat, const char* what) {
  if (!std::isfinite(lat) || lat < -90 || lat > 90) {
    throw std::invalid_argument(std::string(what) + " " + std::to_string(lat) +
                                " is outside [-90, 90] degrees");
  }
}

}  // namespace

std::vector<TileKey> TilesCoveringRect(const Body& body, const Mapping& mapping,
                                       const LatLonRect& rect, int level, std::size_t max_tiles) {
  CheckLatitude(rect.lat_min, "rectangle lat_min");
  CheckLatitude(rect.lat_max, "rectangle lat_max");
  if (rect.lat_min > rect.lat_max) {
    throw std::invalid_argument("rectangle lat_min exceeds lat_max");
  }
  if (!std::isfinite(rect.lon_min) || !std::isfinite(rect.lon_max)) {
    throw std::invalid_argument("rectangle longitudes must be finite");
  }
  LatLonRect r = rect;
  const bool whole = rect.lon_max - rect.lon_min >= 360;
  r.lon_min = whole ? -180 : WrapLongitude(rect.lon_min);
  r.lon_max = whole ? 180 : WrapLongitude(rect.lon_max);
  return Cover(body, mapping, RectRegion(body, r), level, max_tiles);
}

std::vector<TileKey> TilesCoveringCap(const Body& body, const Mapping& mapping,
                                      const SphericalCap& cap, int level, std::size_t max_tiles) {
  CheckLatitude(cap.center.lat, "cap centre latitude");
  if (!std::isfinite(cap.center.lon)) {
    throw std::invalid_argument("cap centre longitude must be finite");
  }
  if (!std::isfinite(cap.radius) || !(cap.radius > 0 && cap.radius <= 180)) {
    throw std::invalid_argument("cap radius " + std::to_string(cap.radius) +
                                " degrees is outside (0, 180]");
  }
  return Cover(body, mapping, CapRegion(body, cap), level, max_tiles);
}

}  // namespace planet
