// libplanet: the coordinate chain.
//
// This header names every coordinate system libplanet uses, in the order data
// flows through them when a place on the planet is looked up in a pyramid,
// and holds the small conversions between neighbours in the chain. Each
// conversion is named after the step it takes (FaceUVToDirection, ...).
//
//  1. Geodetic (lat, lon), degrees.
//     lat in [-90, 90] (north positive), lon in [-180, 180) (east positive);
//     any finite longitude is accepted and wrapped. Geodetic latitude is the
//     angle between the body's ellipsoid normal and the equatorial plane.
//     Heights, where they occur, are metres along that normal.
//     WrapLongitude (below) does the wrapping; Body (body.h) holds the radii.
//
//  2. ECEF (X, Y, Z), metres. Body-fixed, right-handed, origin at the centre:
//     +X points to (lat 0, lon 0), +Y to (lat 0, lon 90 E), +Z to the north
//     pole. Conversions 1 <-> 2 are GeographicLib's (see body.h).
//
//  3. Direction d, a unit vector in the ECEF axes: the ray from the centre
//     through the surface point. For an ellipsoid this is the *geocentric*
//     direction, not the ellipsoid normal, exactly as PROJ's `qsc` does, so
//     that the cube is centred on the body and each face covers one sixth of
//     the directions. For a sphere the two coincide.
//     Body::GeodeticToDirection / DirectionToGeodetic take steps 1 <-> 3 in
//     one go (tan(geocentric lat) = (b/a)^2 tan(geodetic lat), lon unchanged);
//     LatLonToFaceUV / FaceUVToLatLon (tile.h) chain steps 1 <-> 5.
//
//  4. (face, u, v): the standard cube map (gnomonic projection of d onto the
//     face's plane), u, v in [-1, 1]. Faces follow the survey's order:
//
//        face  normal  u axis  v axis   centre (lat, lon)
//          0     +X      +Y      +Z       (0, 0)
//          1     -X      -Y      +Z       (0, 180)
//          2     +Y      -X      +Z       (0, 90)
//          3     -Y      +X      +Z       (0, -90)
//          4     +Z      +Y      -X       north pole
//          5     -Z      +Y      +X       south pole
//
//     u = (d . u_axis) / (d . normal), v = (d . v_axis) / (d . normal).
//     Every frame is right-handed (u_axis x v_axis = normal), so a face seen
//     from outside the planet has u to the right and v up. On the four
//     equatorial faces u points east and v north. The north face continues
//     face 0 upwards (its v = -1 edge is face 0's v = +1 edge, same u), the
//     south face continues face 0 downwards (its v = +1 edge is face 0's
//     v = -1 edge, same u).
//
//     Edge rule: a direction lies on the face whose axis has the largest
//     absolute component; where several tie (points exactly on a cube edge
//     or corner) the face with the lowest number wins. So an edge point
//     between faces 0 and 2 belongs to face 0, and the corner shared by
//     faces 0, 2 and 4 belongs to face 0.
//
//  5. (face, u', v'): adjusted coordinates of the chosen mapping (mapping.h),
//     u', v' in [-1, 1]. The mapping moves points within a face and keeps the
//     face's edges and corners fixed; the gnomonic mapping is the identity.
//     Tiles and pixels are regular grids in (u', v'). A grid that reaches past
//     a face edge (a tile border) continues on the neighbouring face:
//     UnfoldAdjusted (below) folds such a point over the cube edge.
//
//  6. (face, s, t): image coordinates of a face, s, t in [0, 1]:
//     s = (u' + 1) / 2 grows to the right, t = (1 - v') / 2 grows downwards
//     (image rows), so an equatorial face's image shows north up and east to
//     the right.
//
//  7. Tile (face, level, x, y): level L >= 0 splits a face into 2^L x 2^L
//     tiles; x = floor(s 2^L), y = floor(t 2^L), both in [0, 2^L), with y = 0
//     the top row. Points with s = 1 (t = 1) go to the last column (row).
//     See tile.h for keys, ids, neighbours and bounds: TileKey (whose 64-bit
//     id orders tiles face by face along a Hilbert curve, laid out like
//     S2CellId), LocateTile (steps 1 -> 7) and TileCorners / TileCenter
//     (7 -> 1).
//
//  8. Pixel (px, py) within a tile of N x N interior pixels and a border of B
//     pixels: the stored image is (N + 2B) x (N + 2B). Continuous pixel
//     coordinates follow the pixel-is-area convention: stored pixel (i, j)
//     covers [i, i + 1) x [j, j + 1) and its centre is (i + 0.5, j + 0.5).
//     px = (s 2^L - x) N + B, py = (t 2^L - y) N + B. Interior pixels are
//     those with B <= px, py < N + B; border pixels repeat the neighbouring
//     tiles' samples (across cube edges too). LocatePixel (tile.h) takes a
//     place through the whole chain to a tile and this pixel position.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace planet {

/// A cube face number, 0..5, in the order of the table above.
using Face = int;

/// Number of cube faces.
inline constexpr int kFaceCount = 6;

/// A geodetic position (step 1), degrees: lat in [-90, 90], lon in
/// [-180, 180) where a function returns one.
struct LatLon {
  double lat = 0;
  double lon = 0;
};

/// `lon` (degrees, any finite value) wrapped to [-180, 180), exactly (the
/// remainder is computed without rounding error).
inline double WrapLongitude(double lon) {
  if (lon >= -180.0 && lon < 180.0) return lon;
  double r = std::remainder(lon, 360.0);  // exact, in [-180, 180]
  if (r >= 180.0) r -= 360.0;
  return r;
}

/// A 3-vector in the ECEF axes (a direction, or a position in metres).
struct Vec3 {
  double x = 0, y = 0, z = 0;
};

/// A point on a face: standard (u, v) or adjusted (u', v'), in [-1, 1].
template <typename T>
struct FaceUV {
  Face face = 0;
  T u = 0;
  T v = 0;
};

/// The axes of one face in ECEF: outward normal, u axis, v axis (unit
/// vectors along the coordinate axes).
struct FaceFrame {
  Vec3 normal, u_axis, v_axis;
};

/// The frame of `face` (0..5), as in the table at the top of this header.
constexpr FaceFrame GetFaceFrame(Face face) {
  constexpr FaceFrame kFrames[kFaceCount] = {
      {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}},    // 0: +X
      {{-1, 0, 0}, {0, -1, 0}, {0, 0, 1}},  // 1: -X
      {{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}},   // 2: +Y
      {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},   // 3: -Y
      {{0, 0, 1}, {0, 1, 0}, {-1, 0, 0}},   // 4: +Z
      {{0, 0, -1}, {0, 1, 0}, {1, 0, 0}},   // 5: -Z
  };
  return kFrames[face];
}

/// The face that a (not necessarily unit, non-zero) direction lies on, by the
/// edge rule above: largest absolute component, ties to the lowest face.
inline Face DirectionToFace(const Vec3& d) {
  const double ax = std::fabs(d.x), ay = std::fabs(d.y), az = std::fabs(d.z);
  if (ax >= ay && ax >= az) return d.x >= 0 ? 0 : 1;
  if (ay >= az) return d.y >= 0 ? 2 : 3;
  return d.z >= 0 ? 4 : 5;
}

/// Standard (u, v) of direction d on the given face. d need not be unit
/// length; d . normal must be positive (d on or near that face).
inline FaceUV<double> DirectionToFaceUV(Face face, const Vec3& d) {
  // Every frame axis is a signed coordinate axis, so each dot product is a
  // signed component: exact, no rounding beyond the division.
  switch (face) {
    case 0: return {0, d.y / d.x, d.z / d.x};
    case 1: return {1, d.y / d.x, -d.z / d.x};
    case 2: return {2, -d.x / d.y, d.z / d.y};
    case 3: return {3, -d.x / d.y, -d.z / d.y};
    case 4: return {4, d.y / d.z, -d.x / d.z};
    default: return {5, -d.y / d.z, -d.x / d.z};
  }
}

/// Face and standard (u, v) of a non-zero direction, by the edge rule: the
/// same result, bit for bit, as DirectionToFaceUV(DirectionToFace(d), d),
/// computed without branches (face numbers make it table lookups), as the
/// hot path of a query wants.
inline FaceUV<double> DirectionToFaceUV(const Vec3& d) {
  const double c[3] = {d.x, d.y, d.z};
  const double ax = std::fabs(d.x), ay = std::fabs(d.y), az = std::fabs(d.z);
  // Axis 0 unless y or z is larger, then 1 unless z is larger than y: in
  // integer arithmetic on the comparisons (compilers turn ?: into branches).
  const int not_x = (ax < ay) | (ax < az);
  const int axis = not_x + (not_x & (ay < az));
  const Face face = 2 * axis + (c[axis] < 0);
  // Per face: the component and sign that give u and v (see the switch above).
  static constexpr int kU[kFaceCount] = {1, 1, 0, 0, 1, 1};
  static constexpr int kV[kFaceCount] = {2, 2, 2, 2, 0, 0};
  static constexpr double kSignU[kFaceCount] = {1, 1, -1, -1, 1, -1};
  static constexpr double kSignV[kFaceCount] = {1, -1, 1, -1, -1, -1};
  const double n = c[axis];
  return {face, kSignU[face] * c[kU[face]] / n, kSignV[face] * c[kV[face]] / n};
}

/// The (not normalised) direction normal + u u_axis + v v_axis of a
/// standard face point; its length is sqrt(1 + u^2 + v^2).
inline Vec3 FaceUVToDirectionUnnormalized(Face face, double u, double v) {
  switch (face) {
    case 0: return {1, u, v};
    case 1: return {-1, -u, v};
    case 2: return {-u, 1, v};
    case 3: return {u, -1, v};
    case 4: return {-v, u, 1};
    default: return {v, u, -1};
  }
}

/// The unit direction of a standard face point (face, u, v).
inline Vec3 FaceUVToDirection(Face face, double u, double v) {
  Vec3 d = FaceUVToDirectionUnnormalized(face, u, v);
  const double inv = 1.0 / std::sqrt(1.0 + u * u + v * v);
  return {d.x * inv, d.y * inv, d.z * inv};
}

/// The face and in-face adjusted coordinates of a point given in the
/// *unfolded* adjusted coordinates of `face`, where |u'| or |v'| may exceed 1
/// (tile borders reach across face edges). A point beyond an edge is folded
/// over that cube edge onto the neighbouring face at the same depth from the
/// edge, in the neighbour's adjusted coordinates, with the along-edge
/// coordinate kept: since every mapping keeps edges fixed and treats the
/// faces alike, the neighbour's pixel grid continues this face's. A point
/// beyond two edges (past a cube corner, where only three faces meet) folds
/// across the edge it is further beyond and is then clamped onto that face.
/// Points within [-1, 1]^2 are returned unchanged.
inline FaceUV<double> UnfoldAdjusted(Face face, double u, double v) {
  for (int pass = 0; pass < 2; ++pass) {
    const double eu = std::fabs(u) - 1, ev = std::fabs(v) - 1;
    if (eu <= 0 && ev <= 0) return {face, u, v};
    if (pass == 1) {  // past a corner: clamp onto the face reached
      return {face, std::fmax(-1.0, std::fmin(1.0, u)), std::fmax(-1.0, std::fmin(1.0, v))};
    }
    const FaceFrame f = GetFaceFrame(face);
    // The cube point face + u u_axis + v v_axis lies in this face's plane,
    // beyond the edge whose outward axis is `out`; fold it onto the face
    // whose normal is `out`: depth d past the edge becomes depth d into it.
    const bool across_u = eu >= ev;
    const double w = across_u ? u : v;
    const Vec3 out = across_u ? f.u_axis : f.v_axis;
    const double sign = w > 0 ? 1 : -1;
    const double depth = std::fabs(w) - 1;
    const Vec3 n = {sign * out.x, sign * out.y, sign * out.z};  // neighbour's normal
    const Vec3 along = across_u ? f.v_axis : f.u_axis;
    const double a = across_u ? v : u;  // along-edge coordinate
    // Folded cube point: n + (1 - depth) * normal + a * along.
    const Vec3 p = {n.x + (1 - depth) * f.normal.x + a * along.x,
                    n.y + (1 - depth) * f.normal.y + a * along.y,
                    n.z + (1 - depth) * f.normal.z + a * along.z};
    const Face next = DirectionToFace(n);
    const FaceFrame g = GetFaceFrame(next);
    face = next;
    u = p.x * g.u_axis.x + p.y * g.u_axis.y + p.z * g.u_axis.z;
    v = p.x * g.v_axis.x + p.y * g.v_axis.y + p.z * g.v_axis.z;
  }
  return {face, u, v};
}

/// Image coordinate s in [0, 1] (rightwards) of adjusted u' in [-1, 1].
constexpr double UToS(double u) { return 0.5 * (u + 1.0); }
/// Image coordinate t in [0, 1] (downwards) of adjusted v' in [-1, 1].
constexpr double VToT(double v) { return 0.5 * (1.0 - v); }
/// Adjusted u' of image coordinate s.
constexpr double SToU(double s) { return 2.0 * s - 1.0; }
/// Adjusted v' of image coordinate t.
constexpr double TToV(double t) { return 1.0 - 2.0 * t; }

}  // namespace planet
