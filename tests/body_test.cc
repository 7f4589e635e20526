#include "planet/body.h"

#include <gtest/gtest.h>

#include <GeographicLib/Ellipsoid.hpp>
#include <GeographicLib/Geocentric.hpp>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace planet {
namespace {

std::string ParseError(const std::string& text) {
  try {
    Body::Parse(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Body, BuiltInBodies) {
  const Body wgs84;
  EXPECT_EQ(wgs84.ToString(), "wgs84");
  EXPECT_EQ(wgs84.equatorial_radius(), 6378137.0);
  EXPECT_NEAR(wgs84.polar_radius(), 6356752.314245, 1e-6);
  EXPECT_NEAR(1 / wgs84.flattening(), 298.257223563, 1e-8);
  EXPECT_FALSE(wgs84.is_sphere());

  const Body sphere = Body::Parse("sphere");
  EXPECT_TRUE(sphere.is_sphere());
  EXPECT_EQ(sphere.equatorial_radius(), 6371008.8);
  EXPECT_EQ(sphere.ToString(), "sphere");

  const Body moon = Body::Parse("moon");
  EXPECT_EQ(moon.equatorial_radius(), 1737400.0);
  EXPECT_TRUE(moon.is_sphere());
  EXPECT_EQ(moon.ToString(), "moon");

  const Body mars = Body::Parse("mars");
  EXPECT_EQ(mars.equatorial_radius(), 3396190.0);
  EXPECT_EQ(mars.polar_radius(), 3376200.0);
  EXPECT_EQ(mars.ToString(), "mars");
  EXPECT_EQ(Body::Parse("wgs84"), wgs84);
}

TEST(Body, ParsesRadii) {
  const Body s = Body::Parse("sphere:1000.5");
  EXPECT_EQ(s.equatorial_radius(), 1000.5);
  EXPECT_EQ(s.polar_radius(), 1000.5);
  EXPECT_EQ(s.ToString(), "sphere:1000.5");
  const Body e = Body::Parse("7000000,6990000");
  EXPECT_EQ(e.equatorial_radius(), 7e6);
  EXPECT_EQ(e.polar_radius(), 6.99e6);
  EXPECT_EQ(e.ToString(), "7000000,6990000");
  EXPECT_EQ(Body::Parse(e.ToString()), e);
  EXPECT_TRUE(Body::Parse("5000,5000").is_sphere());
}

TEST(Body, RejectsBadInputWithClearMessages) {
  EXPECT_EQ(ParseError("earth"),
            "invalid body 'earth': expected wgs84, sphere, moon, mars, sphere:R or a,b "
            "(radii in metres)");
  EXPECT_EQ(ParseError("sphere:abc"),
            "invalid body 'sphere:abc': expected 'sphere:R' with R a radius in metres");
  EXPECT_EQ(ParseError("sphere:-5"),
            "invalid body 'sphere:-5': radius -5 m is out of range: it must be finite and "
            "in [1, 1000000000] metres");
  EXPECT_EQ(ParseError("sphere:inf"),
            "invalid body 'sphere:inf': radius inf m is out of range: it must be finite and "
            "in [1, 1000000000] metres");
  EXPECT_EQ(ParseError("1,2,3"),
            "invalid body '1,2,3': expected 'a,b' with a, b the equatorial and polar radii "
            "in metres");
  EXPECT_EQ(ParseError("6000,7000"),
            "invalid body '6000,7000': polar radius b = 7000 m exceeds equatorial radius "
            "a = 6000 m (only oblate bodies, b <= a, are supported)");
  EXPECT_EQ(ParseError("6000,1000"),
            "invalid body '6000,1000': b / a = 0.16666666666666666 is below 0.8 "
            "(flattening above 0.2 is not supported)");
  EXPECT_EQ(ParseError("nan,1"),
            "invalid body 'nan,1': equatorial radius a = nan m is out of range: it must be "
            "finite and in [1, 1000000000] metres");
  EXPECT_THROW(Body::Sphere(0), std::invalid_argument);
  EXPECT_THROW(Body::Ellipsoid(1e10, 1e10), std::invalid_argument);
}

TEST(Body, SurfaceArea) {
  const Body s = Body::Sphere(1000);
  EXPECT_NEAR(s.SurfaceArea(), 4 * std::numbers::pi * 1e6, 1e-6);
  // WGS84's area, from GeographicLib's documentation: 510065621.7241 km^2.
  EXPECT_NEAR(Body().SurfaceArea(), 5.100656217240886e14, 1e3);
}

// The round trip direction -> geodetic -> direction, and agreement with
// GeographicLib's geocentric latitude and ECEF conversion.
TEST(Body, GeodeticDirectionRoundTripAndGeographicLibAgreement) {
  for (const Body& body : {Body(), Body::Mars(), Body::Sphere(), Body::Ellipsoid(1e6, 0.85e6)}) {
    const GeographicLib::Ellipsoid ellipsoid(body.equatorial_radius(), body.flattening());
    for (int i = 0; i <= 360; ++i) {
      const double lat = -90 + 0.5 * i;
      const double lon = -180 + 1.37 * i;
      const Vec3 d = body.GeodeticToDirection(lat, lon);
      EXPECT_NEAR(d.x * d.x + d.y * d.y + d.z * d.z, 1.0, 1e-15);
      const LatLon g = body.DirectionToGeodetic(d);
      EXPECT_NEAR(g.lat, lat, 1e-12);
      if (std::fabs(lat) < 90) {
        EXPECT_NEAR(g.lon, WrapLongitude(lon), 1e-12) << lat;
      }
      // The geocentric direction is that of the ECEF surface point.
      const Vec3 p = body.GeodeticToEcef(lat, lon);
      const double r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
      EXPECT_NEAR(p.x / r, d.x, 1e-15);
      EXPECT_NEAR(p.y / r, d.y, 1e-15);
      EXPECT_NEAR(p.z / r, d.z, 1e-15);
      // Latitudes against GeographicLib::Ellipsoid.
      const double geocentric = body.GeodeticToGeocentricLatitude(lat);
      EXPECT_NEAR(geocentric, ellipsoid.GeocentricLatitude(lat), 1e-12);
      EXPECT_NEAR(body.GeocentricToGeodeticLatitude(geocentric), lat, 1e-12);
      EXPECT_NEAR(std::asin(d.z) * 180 / std::numbers::pi, geocentric, 1e-6);
      // The surface point in that direction is the ECEF point.
      const Vec3 q = body.DirectionToSurface(d);
      EXPECT_NEAR(q.x, p.x, 1e-8 * r);
      EXPECT_NEAR(q.y, p.y, 1e-8 * r);
      EXPECT_NEAR(q.z, p.z, 1e-8 * r);
      double h = 1;
      const LatLon back = body.EcefToGeodetic(p, &h);
      EXPECT_NEAR(back.lat, lat, 1e-9);
      EXPECT_NEAR(h, 0, 1e-6);
    }
  }
}

TEST(Body, ExactAtPolesAndSpecialLongitudes) {
  const Body body;
  const Vec3 n = body.GeodeticToDirection(90, 123);
  EXPECT_EQ(n.x, 0);
  EXPECT_EQ(n.y, 0);
  EXPECT_EQ(n.z, 1);
  const Vec3 s = body.GeodeticToDirection(-90, -45);
  EXPECT_EQ(s.z, -1);
  EXPECT_EQ(body.DirectionToGeodetic({0, 0, 1}).lat, 90);
  EXPECT_EQ(body.DirectionToGeodetic({0, 0, -2}).lat, -90);
  const Vec3 e = body.GeodeticToDirection(0, 90);
  EXPECT_EQ(e.x, 0);
  EXPECT_EQ(e.y, 1);
  const Vec3 w = body.GeodeticToDirection(0, 180);
  EXPECT_EQ(w.x, -1);
  EXPECT_EQ(w.y, 0);
  const Vec3 d45 = body.GeodeticToDirection(0, 45);
  EXPECT_EQ(d45.x, d45.y);
  EXPECT_EQ(body.DirectionToGeodetic({-1, 0, 0}).lon, -180);  // [-180, 180)
  EXPECT_EQ(body.GeodeticToGeocentricLatitude(90), 90);
  EXPECT_EQ(body.GeodeticToGeocentricLatitude(0), 0);
  EXPECT_EQ(body.GeodeticToGeocentricLatitude(-90), -90);
}

TEST(Body, WrapsLongitude) {
  EXPECT_EQ(WrapLongitude(180), -180);
  EXPECT_EQ(WrapLongitude(-180), -180);
  EXPECT_EQ(WrapLongitude(540), -180);
  EXPECT_EQ(WrapLongitude(190), -170);
  EXPECT_EQ(WrapLongitude(-190), 170);
  EXPECT_EQ(WrapLongitude(7.98 + 3600), WrapLongitude(7.98 + 3600));
  EXPECT_NEAR(WrapLongitude(7.98 + 3600), 7.98, 1e-12);
  EXPECT_EQ(WrapLongitude(1e300), std::remainder(1e300, 360.0));
  const Body body;
  const Vec3 a = body.GeodeticToDirection(10, 370), b = body.GeodeticToDirection(10, 10);
  EXPECT_NEAR(a.x, b.x, 1e-15);
  EXPECT_NEAR(a.y, b.y, 1e-15);
}

TEST(Body, GeodesicPolygonArea) {
  const Body sphere = Body::Sphere(1);
  // The octant (0..90 lat, 0..90 lon) is one eighth of the sphere.
  const LatLon octant[] = {{0, 0}, {0, 90}, {90, 0}};
  EXPECT_NEAR(sphere.GeodesicPolygonArea(octant), 4 * std::numbers::pi / 8, 1e-12);
  const Body wgs84;
  EXPECT_NEAR(wgs84.GeodesicPolygonArea(octant), wgs84.SurfaceArea() / 8, 1e2);
}

}  // namespace
}  // namespace planet
