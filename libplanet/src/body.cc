#include "planet/body.h"

#include <GeographicLib/Ellipsoid.hpp>
#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/GeodesicLine.hpp>
#include <GeographicLib/PolygonArea.hpp>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include "angles.h"

namespace planet {

struct Body::Geodesy {
  Geodesy(double a, double f) : geocentric(a, f), ellipsoid(a, f), geodesic(a, f) {}
  GeographicLib::Geocentric geocentric;
  GeographicLib::Ellipsoid ellipsoid;
  GeographicLib::Geodesic geodesic;
};

namespace {

constexpr double kWgs84A = 6378137.0;
constexpr double kWgs84F = 1 / 298.257223563;

// Shortest round-trip digits in fixed notation ("7000000", not "7e+06").
std::string ShortestDigits(double x) {
  if (!std::isfinite(x)) return std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  char buf[400];
  const auto r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::fixed);
  return std::string(buf, r.ptr);
}

// Parses the whole of `text` as a double; false otherwise.
bool ParseNumber(std::string_view text, double& x) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, x);
  return begin != end && ec == std::errc() && ptr == end;
}

void CheckRadius(double r, const std::string& what, const std::string& context) {
  if (!std::isfinite(r) || !(r >= Body::kMinRadius && r <= Body::kMaxRadius)) {
    throw std::invalid_argument(context + what + " " + ShortestDigits(r) +
                                " m is out of range: it must be finite and in [" +
                                ShortestDigits(Body::kMinRadius) + ", " +
                                ShortestDigits(Body::kMaxRadius) + "] metres");
  }
}

void CheckAxes(double a, double b, const std::string& context) {
  CheckRadius(a, "equatorial radius a =", context);
  CheckRadius(b, "polar radius b =", context);
  if (b > a) {
    throw std::invalid_argument(context + "polar radius b = " + ShortestDigits(b) +
                                " m exceeds equatorial radius a = " + ShortestDigits(a) +
                                " m (only oblate bodies, b <= a, are supported)");
  }
  if (b < Body::kMinAxisRatio * a) {
    throw std::invalid_argument(context + "b / a = " + ShortestDigits(b / a) + " is below " +
                                ShortestDigits(Body::kMinAxisRatio) +
                                " (flattening above 0.2 is not supported)");
  }
}

std::string DefaultName(double a, double b) {
  if (a == b) {
    return a == Body::kMeanEarthRadius ? "sphere" : "sphere:" + ShortestDigits(a);
  }
  return ShortestDigits(a) + "," + ShortestDigits(b);
}

}  // namespace

Body::Body(double a, double b, std::string name, double flattening)
    : a_(a),
      b_(b),
      axis_ratio2_((b / a) * (b / a)),
      name_(std::move(name)),
      geodesy_(std::make_shared<const Geodesy>(a, flattening)) {}

Body::Body(double a, double b, std::string name) : Body(a, b, std::move(name), (a - b) / a) {}

// GeographicLib gets WGS84's defining flattening rather than one recomputed
// from b, so that its results match other WGS84 software bit for bit.
Body::Body() : Body(kWgs84A, kWgs84A * (1 - kWgs84F), "wgs84", kWgs84F) {}

Body Body::Sphere(double radius) {
  CheckRadius(radius, "radius", "sphere: ");
  return Body(radius, radius, DefaultName(radius, radius));
}

Body Body::Ellipsoid(double a, double b) {
  CheckAxes(a, b, "ellipsoid: ");
  return Body(a, b, DefaultName(a, b));
}

Body Body::Moon() { return Body(1737400.0, 1737400.0, "moon"); }
Body Body::Mars() { return Body(3396190.0, 3376200.0, "mars"); }

Body Body::Parse(std::string_view text) {
  const std::string quoted = "invalid body '" + std::string(text) + "': ";
  if (text == "wgs84") return Wgs84();
  if (text == "sphere") return Sphere();
  if (text == "moon") return Moon();
  if (text == "mars") return Mars();
  constexpr std::string_view kSpherePrefix = "sphere:";
  if (text.starts_with(kSpherePrefix)) {
    double r = 0;
    if (!ParseNumber(text.substr(kSpherePrefix.size()), r)) {
      throw std::invalid_argument(quoted + "expected 'sphere:R' with R a radius in metres");
    }
    CheckRadius(r, "radius", quoted);
    return Body(r, r, DefaultName(r, r));
  }
  const std::size_t comma = text.find(',');
  if (comma != std::string_view::npos) {
    double a = 0, b = 0;
    if (!ParseNumber(text.substr(0, comma), a) || !ParseNumber(text.substr(comma + 1), b)) {
      throw std::invalid_argument(
          quoted + "expected 'a,b' with a, b the equatorial and polar radii in metres");
    }
    CheckAxes(a, b, quoted);
    return Body(a, b, DefaultName(a, b));
  }
  throw std::invalid_argument(
      quoted + "expected wgs84, sphere, moon, mars, sphere:R or a,b (radii in metres)");
}

double Body::SurfaceArea() const { return geodesy_->ellipsoid.Area(); }

Vec3 Body::GeodeticToDirection(double lat, double lon) const {
  const detail::SinCos p = detail::SinCosDegrees(lat);
  const detail::SinCos l = detail::SinCosDegrees(WrapLongitude(lon));
  // The surface point is (N cos(lat) cos(lon), N cos(lat) sin(lon),
  // N (b/a)^2 sin(lat)); N drops out on normalising.
  const double z = axis_ratio2_ * p.sin;
  const double inv = 1.0 / std::sqrt(p.cos * p.cos + z * z);
  const double c = p.cos * inv;
  return {c * l.cos, c * l.sin, z * inv};
}

LatLon Body::DirectionToGeodetic(const Vec3& d) const {
  const double r = std::sqrt(d.x * d.x + d.y * d.y);
  // tan(geodetic) = tan(geocentric) / (b/a)^2 = d.z / (r (b/a)^2).
  const double lat = detail::Atan2Degrees(d.z, r * axis_ratio2_);
  const double lon = r == 0 ? 0.0 : detail::Atan2Degrees(d.y, d.x);
  return {lat, lon >= 180.0 ? lon - 360.0 : lon};
}

double Body::GeodeticToGeocentricLatitude(double lat) const {
  if (!(std::fabs(lat) <= 90)) return lat;  // out of range or NaN: unspecified
  const detail::SinCos p = detail::SinCosDegrees(lat);
  return detail::Atan2Degrees(axis_ratio2_ * p.sin, p.cos);
}

double Body::GeocentricToGeodeticLatitude(double lat) const {
  if (!(std::fabs(lat) <= 90)) return lat;  // out of range or NaN: unspecified
  const detail::SinCos p = detail::SinCosDegrees(lat);
  return detail::Atan2Degrees(p.sin, axis_ratio2_ * p.cos);
}

double Body::GeodeticToAuthalicLatitude(double lat) const {
  return geodesy_->ellipsoid.AuthalicLatitude(lat);
}

Vec3 Body::GeodeticToEcef(double lat, double lon, double height) const {
  Vec3 p;
  geodesy_->geocentric.Forward(lat, WrapLongitude(lon), height, p.x, p.y, p.z);
  return p;
}

LatLon Body::EcefToGeodetic(const Vec3& p, double* height) const {
  LatLon g;
  double h = 0;
  geodesy_->geocentric.Reverse(p.x, p.y, p.z, g.lat, g.lon, h);
  g.lon = WrapLongitude(g.lon);
  if (height) *height = h;
  return g;
}

Vec3 Body::DirectionToSurface(const Vec3& d) const {
  // Solve t^2 ((x^2 + y^2) / a^2 + z^2 / b^2) = 1 for the ray t d.
  const double q = (d.x * d.x + d.y * d.y) / (a_ * a_) + d.z * d.z / (b_ * b_);
  const double t = 1.0 / std::sqrt(q);
  return {t * d.x, t * d.y, t * d.z};
}

Vec3 Body::GeodeticNormal(double lat, double lon) const {
  // Exact at multiples of 90 degrees (the poles: (0, 0, +-1)).
  const detail::SinCos p = detail::SinCosDegrees(lat);
  const detail::SinCos l = detail::SinCosDegrees(WrapLongitude(lon));
  return {p.cos * l.cos, p.cos * l.sin, p.sin};
}

Vec3 Body::SurfaceNormal(const Vec3& p) const {
  const Vec3 n = {p.x / (a_ * a_), p.y / (a_ * a_), p.z / (b_ * b_)};
  const double inv = 1.0 / std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
  return {n.x * inv, n.y * inv, n.z * inv};
}

Body::LocalFrame Body::EastNorthUp(double lat, double lon) const {
  const detail::SinCos p = detail::SinCosDegrees(lat);
  const detail::SinCos l = detail::SinCosDegrees(WrapLongitude(lon));
  LocalFrame f;
  f.east = {-l.sin, l.cos, 0};
  f.north = {-p.sin * l.cos, -p.sin * l.sin, p.cos};
  f.up = {p.cos * l.cos, p.cos * l.sin, p.sin};
  return f;
}

double Body::GeodesicPolygonArea(std::span<const LatLon> vertices) const {
  GeographicLib::PolygonArea polygon(geodesy_->geodesic);
  for (const LatLon& v : vertices) polygon.AddPoint(v.lat, v.lon);
  double perimeter = 0, area = 0;
  polygon.Compute(false, true, perimeter, area);
  area = std::fabs(area);
  // The polygon splits the body in two; report the smaller part.
  return std::min(area, SurfaceArea() - area);
}

double Body::GeodesicDistance(const LatLon& from, const LatLon& to) const {
  double s12 = 0;
  geodesy_->geodesic.Inverse(from.lat, from.lon, to.lat, to.lon, s12);
  return s12;
}

std::vector<LatLon> Body::GeodesicPoints(const LatLon& from, const LatLon& to, int n,
                                         std::vector<double>* distances) const {
  if (n < 2) throw std::invalid_argument("a geodesic path needs at least 2 points, not " +
                                         std::to_string(n));
  for (const LatLon* p : {&from, &to}) {
    if (!(p->lat >= -90 && p->lat <= 90) || !std::isfinite(p->lon)) {
      throw std::invalid_argument("geodesic end point has latitude " + std::to_string(p->lat) +
                                  " outside [-90, 90] or a non-finite longitude");
    }
  }
  const GeographicLib::GeodesicLine line = geodesy_->geodesic.InverseLine(
      from.lat, from.lon, to.lat, to.lon,
      GeographicLib::Geodesic::LATITUDE | GeographicLib::Geodesic::LONGITUDE |
          GeographicLib::Geodesic::DISTANCE_IN);
  const double total = line.Distance();
  std::vector<LatLon> points(static_cast<std::size_t>(n));
  if (distances) distances->assign(points.size(), 0.0);
  for (int k = 0; k < n; ++k) {
    // The ends are the inputs themselves, not the line evaluated there.
    LatLon p;
    const double s = k == n - 1 ? total : total * k / (n - 1);
    if (k == 0) {
      p = from;
    } else if (k == n - 1) {
      p = to;
    } else {
      line.Position(s, p.lat, p.lon);
    }
    p.lon = WrapLongitude(p.lon);
    points[static_cast<std::size_t>(k)] = p;
    if (distances) (*distances)[static_cast<std::size_t>(k)] = s;
  }
  return points;
}

}  // namespace planet
