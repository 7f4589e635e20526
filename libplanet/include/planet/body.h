// libplanet: the body a pyramid covers (a sphere or an oblate ellipsoid of
// revolution) and the steps 1 -> 3 of the coordinate chain (coords.h):
// geodetic (lat, lon) <-> ECEF position <-> geocentric direction.
//
// The geodesy is GeographicLib's (Geocentric for geodetic <-> ECEF, Ellipsoid
// for the latitude conversions, Geodesic / PolygonArea for geodesic areas);
// it stays behind this header, so users of libplanet need none of its
// headers. The one step on the hot path of a query, GeodeticToDirection, is
// written out here without GeographicLib: the geocentric direction of the
// surface point at geodetic latitude lat is (cos lat cos lon, cos lat sin lon,
// (b/a)^2 sin lat), normalised, because tan(geocentric) = (b/a)^2
// tan(geodetic); no extra trigonometry, and exact at the poles.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "planet/coords.h"

namespace planet {

/// A sphere (a = b) or an oblate ellipsoid of revolution (a > b) centred on
/// the ECEF origin with its polar axis along +Z (coords.h, step 2).
///
/// Cheap to copy (shared immutable state); thread-safe.
class Body {
 public:
  /// The mean Earth radius R1 = (2a + b) / 3 of WGS84, metres: the default
  /// radius of `sphere`.
  static constexpr double kMeanEarthRadius = 6371008.8;
  /// Radii accepted by the constructors, metres.
  static constexpr double kMinRadius = 1.0;
  static constexpr double kMaxRadius = 1.0e9;
  /// Smallest accepted b / a (a flattening of at most 0.2; Saturn's is 0.098).
  static constexpr double kMinAxisRatio = 0.8;

  /// WGS84 (a = 6378137 m, f = 1/298.257223563).
  Body();

  /// A sphere of `radius` metres. Throws std::invalid_argument unless the
  /// radius is finite and in [kMinRadius, kMaxRadius].
  static Body Sphere(double radius = kMeanEarthRadius);

  /// An ellipsoid with equatorial radius `a` and polar radius `b`, metres.
  /// Throws std::invalid_argument unless both are finite, in [kMinRadius,
  /// kMaxRadius], b <= a and b / a >= kMinAxisRatio. a == b gives a sphere.
  static Body Ellipsoid(double a, double b);

  /// WGS84, the default.
  static Body Wgs84() { return Body(); }
  /// The Moon: IAU sphere of radius 1737400 m.
  static Body Moon();
  /// Mars: IAU 2000 ellipsoid, a = 3396190 m, b = 3376200 m.
  static Body Mars();

  /// The body named by `text`, as the --body option takes it: `wgs84`,
  /// `sphere` (radius kMeanEarthRadius), `moon`, `mars`, `sphere:R` (radius R
  /// metres) or `a,b` (radii in metres). Throws std::invalid_argument with a
  /// message that quotes `text` when it is malformed or out of range.
  static Body Parse(std::string_view text);

  /// The text that Parse reads back as this body: a built-in name where one
  /// matches exactly, else `sphere:R` or `a,b` (shortest round-trip digits).
  std::string ToString() const { return name_; }

  /// Equatorial radius a, metres.
  double equatorial_radius() const { return a_; }
  /// Polar radius b, metres.
  double polar_radius() const { return b_; }
  /// Flattening f = (a - b) / a; 0 for a sphere.
  double flattening() const { return (a_ - b_) / a_; }
  /// (b / a)^2, the factor between tan(geocentric) and tan(geodetic latitude).
  double axis_ratio_squared() const { return axis_ratio2_; }
  /// Whether a == b.
  bool is_sphere() const { return a_ == b_; }
  /// Total surface area, m^2 (4 pi R^2 for a sphere).
  double SurfaceArea() const;

  /// Step 1 -> 3: the unit geocentric direction of the surface point at
  /// geodetic latitude `lat` in [-90, 90] and longitude `lon` (any finite
  /// value), degrees. At lat = +-90 the result is exactly (0, 0, +-1). The
  /// caller checks the latitude range; outside it the result is unspecified.
  Vec3 GeodeticToDirection(double lat, double lon) const;

  /// Step 3 -> 1: geodetic (lat, lon) in degrees of the surface point in the
  /// direction `d` (any non-zero length); lat in [-90, 90], lon in
  /// [-180, 180). The exact inverse of GeodeticToDirection (to ~1e-14
  /// degrees). At the poles (d.x = d.y = 0) the longitude is 0.
  LatLon DirectionToGeodetic(const Vec3& d) const;

  /// Geodetic latitude (degrees) -> geocentric latitude (degrees), by
  /// tan(geocentric) = (b/a)^2 tan(geodetic); exact at 0 and +-90.
  double GeodeticToGeocentricLatitude(double lat) const;
  /// Geocentric latitude (degrees) -> geodetic latitude (degrees).
  double GeocentricToGeodeticLatitude(double lat) const;
  /// Geodetic latitude (degrees) -> authalic latitude (degrees), the
  /// latitude on the sphere of equal area (GeographicLib::Ellipsoid).
  double GeodeticToAuthalicLatitude(double lat) const;

  /// Step 1 -> 2: ECEF position (metres) of geodetic (lat, lon) in degrees
  /// and `height` metres along the ellipsoid normal (GeographicLib::Geocentric).
  Vec3 GeodeticToEcef(double lat, double lon, double height = 0) const;
  /// Step 2 -> 1: geodetic (lat, lon) in degrees of an ECEF position, and
  /// its height above the ellipsoid in metres (GeographicLib::Geocentric).
  LatLon EcefToGeodetic(const Vec3& p, double* height = nullptr) const;

  /// The surface point (metres, ECEF) of the body in direction `d` (any
  /// non-zero length): the intersection of the ray from the centre.
  Vec3 DirectionToSurface(const Vec3& d) const;

  /// The unit outward normal of the ellipsoid (ECEF axes) at geodetic
  /// (lat, lon) degrees: (cos lat cos lon, cos lat sin lon, sin lat), the
  /// direction along which heights are measured ("up"). Exact at the poles.
  Vec3 GeodeticNormal(double lat, double lon) const;
  /// The unit outward normal of the ellipsoid through the surface point
  /// `p` (metres, ECEF): (x / a^2, y / a^2, z / b^2), normalised. For any
  /// other point, the normal of the ellipsoid scaled through it (not the
  /// normal at its foot: use EcefToGeodetic for that).
  Vec3 SurfaceNormal(const Vec3& p) const;

  /// A local right-handed frame at a place, unit vectors in ECEF axes:
  /// east (towards +lon), north (towards +lat) and up (GeodeticNormal);
  /// east x north = up. At a pole, where east is undefined, the limit along
  /// the meridian `lon` is given.
  struct LocalFrame {
    Vec3 east, north, up;
  };
  /// The east-north-up frame at geodetic (lat, lon) degrees.
  LocalFrame EastNorthUp(double lat, double lon) const;

  /// Area in m^2 of the geodesic polygon through `vertices` (geodetic
  /// degrees, in order, not repeating the first), GeographicLib::PolygonArea:
  /// accurate to round-off for |f| <= 0.01. Positive for either orientation
  /// (the smaller of the two regions the polygon bounds).
  double GeodesicPolygonArea(std::span<const LatLon> vertices) const;

  /// The length in metres of the shortest geodesic between geodetic
  /// `from` and `to` (degrees; latitudes in [-90, 90]), GeographicLib::Geodesic
  /// (a great circle on a sphere); accurate to round-off for |f| <= 0.01.
  double GeodesicDistance(const LatLon& from, const LatLon& to) const;

  /// `n` >= 2 points spaced equally along the shortest geodesic from `from`
  /// to `to` (degrees), both ends included: point k lies k / (n - 1) of the
  /// way, at the distance (metres from `from`) stored in `distances` when
  /// that is not null. Longitudes in [-180, 180). Throws
  /// std::invalid_argument for n < 2 or a latitude outside [-90, 90].
  std::vector<LatLon> GeodesicPoints(const LatLon& from, const LatLon& to, int n,
                                     std::vector<double>* distances = nullptr) const;

  /// Bodies are equal when their radii are.
  friend bool operator==(const Body& x, const Body& y) { return x.a_ == y.a_ && x.b_ == y.b_; }

 private:
  struct Geodesy;  // GeographicLib objects, in body.cc
  Body(double a, double b, std::string name);
  Body(double a, double b, std::string name, double flattening);

  double a_, b_;
  double axis_ratio2_;  // (b / a)^2
  std::string name_;
  std::shared_ptr<const Geodesy> geodesy_;
};

}  // namespace planet
