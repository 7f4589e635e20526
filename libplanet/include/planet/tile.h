// libplanet: tiles of the cube map (coords.h, steps 7 and 8).
//
// A tile is one square of the regular 2^L x 2^L grid that level L lays over
// a face in adjusted coordinates (u', v'), named by TileKey (face, level, x,
// y) with x growing rightwards and y downwards (y = 0 is the top row).
//
// Tile ids. Each key has a 64-bit id laid out like S2CellId:
//
//     bit 63..61   60 .. 61-2L       61-2L-1 .. 0
//     [ face ]     [ Hilbert pos ]   1 0 0 ... 0
//
// the face (3 bits), then 2 bits per level for the tile's position along a
// Hilbert curve over the face's 2^L x 2^L grid, then a sentinel 1 bit
// followed by zeros. The lowest set bit thus gives the level (bit 2 (30 - L)),
// ids of different levels never collide, and the ids of all descendants of a
// tile lie in [id_range_min(), id_range_max()] around its own id. Sorting ids
// orders tiles face by face, and within a face along the Hilbert curve: at
// every level, consecutive ids on one face are edge neighbours. Every face
// uses the same curve in its own (x, y) grid (the curve starts at the face's
// top-left tile, (0, 0), and ends at its top-right tile, (2^L - 1, 0)), so
// the curve jumps where it passes from face f to face f + 1.
//
// Neighbours. EdgeNeighbor gives the tile across each of the four edges, on
// another face where the edge is a cube edge; CornerNeighbor the tile that
// touches only the given corner. Where that corner is a cube corner only
// three tiles meet (this tile and its two edge neighbours there), so there is
// no corner neighbour in that direction and CornerNeighbor returns nullopt; a
// tile has 8 neighbours, or 7 when it touches one cube corner (a level >= 1
// corner tile), or 4 at level 0. Neighbours are computed in exact integer
// arithmetic on the cube's surface, from the face frames of coords.h.
//
// Geometry. Corners and centres are the mapping's inverse of the tile's
// (u', v') corners and centre, taken to lat/lon on the body (step 5 -> 1).
// Tile edges are the images of the straight (u', v') edges: great-circle arcs
// for the separable mappings, other curves for qsc, nowell and contcube.
#pragma once

#include <array>
#include <bit>
#include <compare>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "planet/body.h"
#include "planet/coords.h"
#include "planet/mapping.h"

namespace planet {

/// The tile edges, in the tile's own image terms (x right, y down).
enum class TileEdge : std::uint8_t {
  kLeft,    ///< x - 1
  kRight,   ///< x + 1
  kTop,     ///< y - 1
  kBottom,  ///< y + 1
};

/// The tile corners, in image terms; also the order of TileCorners().
enum class TileCorner : std::uint8_t {
  kTopLeft,
  kTopRight,
  kBottomRight,
  kBottomLeft,
};

namespace detail {
struct TileKeyFactory;  // builds checked keys on the library's hot paths
}  // namespace detail

/// A tile: (face, level, x, y). Small value type (12 bytes), ordered by id.
class TileKey {
 public:
  /// Deepest level: 2^30 x 2^30 tiles per face (about 1 cm on Earth).
  static constexpr int kMaxLevel = 30;

  /// The level-0 tile of face 0.
  constexpr TileKey() = default;

  /// Tile (face, level, x, y). Throws std::invalid_argument unless face is in
  /// 0..5, level in 0..kMaxLevel and x, y in [0, 2^level).
  TileKey(Face face, int level, std::uint32_t x, std::uint32_t y);

  /// The key of a valid id (see the header comment). Throws
  /// std::invalid_argument for an id that no tile has.
  static TileKey FromId(std::uint64_t id);
  /// Whether `id` is the id of some tile.
  static bool IsValidId(std::uint64_t id);

  /// Parses the text form `F/L/X/Y` (decimal, no signs or spaces). Throws
  /// std::invalid_argument with a message quoting `text`: malformed, face
  /// out of 0..5, level out of 0..kMaxLevel, x or y out of [0, 2^L).
  static TileKey Parse(std::string_view text);
  /// The text form `F/L/X/Y`.
  std::string ToString() const;

  /// Cube face, 0..5 (coords.h).
  Face face() const { return static_cast<Face>(face_level_ & 0xFF); }
  /// Level, 0..kMaxLevel: the face is split into 2^level x 2^level tiles.
  int level() const { return static_cast<int>(face_level_ >> 8); }
  /// Column, 0 = left; in [0, 2^level).
  std::uint32_t x() const { return xy_[0]; }
  /// Row, 0 = top; in [0, 2^level).
  std::uint32_t y() const { return xy_[1]; }
  /// Tiles per face side at this level, 2^level.
  std::uint32_t tiles_per_side() const { return std::uint32_t{1} << level(); }

  /// The 64-bit id (layout in the header comment).
  std::uint64_t id() const;
  /// Smallest and largest id of a tile contained in this one (itself included).
  std::uint64_t id_range_min() const;
  std::uint64_t id_range_max() const;

  /// The tile one level up. Throws std::logic_error at level 0.
  TileKey parent() const;
  /// The ancestor (or self) at `ancestor_level` in [0, level()]; throws
  /// std::invalid_argument otherwise.
  TileKey parent(int ancestor_level) const;
  /// Child k in 0..3, in Hilbert (id) order. Throws std::logic_error at
  /// kMaxLevel, std::invalid_argument for k outside 0..3.
  TileKey child(int k) const;
  /// The four children, in id order.
  std::array<TileKey, 4> children() const;
  /// Whether `other` is this tile or one of its descendants.
  bool Contains(const TileKey& other) const;

  /// The same-level tile across `edge` (on the adjacent face at a cube edge).
  TileKey EdgeNeighbor(TileEdge edge) const;
  /// The same-level tile that shares only `corner` with this one; nullopt
  /// where that corner is a cube corner (only three tiles meet there).
  std::optional<TileKey> CornerNeighbor(TileCorner corner) const;
  /// The edge neighbours, in TileEdge order.
  std::array<TileKey, 4> EdgeNeighbors() const;
  /// All distinct neighbours (edge ones first, in TileEdge order, then the
  /// existing corner ones in TileCorner order): 8, 7 or (level 0) 4 tiles.
  std::vector<TileKey> AllNeighbors() const;

  /// Keys are equal when face, level, x and y are.
  friend bool operator==(const TileKey& a, const TileKey& b) = default;
  /// Keys order as their ids: face, then Hilbert position, parents before
  /// (and ids around) their descendants' as S2CellId orders.
  friend std::strong_ordering operator<=>(const TileKey& a, const TileKey& b) {
    return a.id() <=> b.id();
  }

 private:
  struct Unchecked {};
  // x and y go in as one 64-bit word: built from two fields, GCC assembles
  // a returned key through memory (two 32-bit stores, one 64-bit load: a
  // store-forwarding stall on every return).
  constexpr TileKey(Unchecked, Face face, int level, std::uint32_t x, std::uint32_t y)
      : xy_(std::bit_cast<std::array<std::uint32_t, 2>>(std::endian::native == std::endian::little
                                                            ? x | std::uint64_t{y} << 32
                                                            : y | std::uint64_t{x} << 32)),
        face_level_(static_cast<std::uint32_t>(face) | static_cast<std::uint32_t>(level) << 8) {}
  friend struct detail::TileKeyFactory;
  std::optional<TileKey> Step(int dx, int dy) const;

  std::array<std::uint32_t, 2> xy_ = {0, 0};  // x, y
  // face | level << 8: one word, so that a key is built and returned in
  // registers (byte fields cost a store-forwarding stall on every return).
  std::uint32_t face_level_ = 0;
};

// ---------------------------------------------------------------------------
// The chain, steps 1 <-> 8.

/// Steps 1 -> 5: adjusted (face, u', v') of geodetic (lat, lon) in degrees
/// on `body` under `mapping`. lat must lie in [-90, 90], lon be finite
/// (wrapped); throws std::invalid_argument otherwise. Faces by the edge rule;
/// u', v' are clamped to [-1, 1] (a mapping may round 1 ulp past an edge).
FaceUV<double> LatLonToFaceUV(const Body& body, const Mapping& mapping, double lat, double lon);
/// Steps 5 -> 1: geodetic (lat, lon) in degrees of adjusted (face, u', v')
/// in [-1, 1]^2; the inverse of LatLonToFaceUV to ~1e-13 degrees (at the
/// poles the longitude is 0).
LatLon FaceUVToLatLon(const Body& body, const Mapping& mapping, const FaceUV<double>& adjusted);

/// Steps 5 -> 7: the level-`level` tile holding adjusted point `adjusted`
/// (s = 1 or t = 1 go to the last column or row). Throws
/// std::invalid_argument for a level outside 0..kMaxLevel.
TileKey FaceUVToTile(const FaceUV<double>& adjusted, int level);

/// Steps 1 -> 7: the tile at `level` that holds geodetic (lat, lon) degrees:
/// always exactly FaceUVToTile(LatLonToFaceUV(body, mapping, lat, lon),
/// level), computed faster (no heap, no GeographicLib; tangent, logistic
/// and tanh use approximations with proven error bounds, and their exact
/// mapping within 2^-40 of a tile edge). Throws
/// std::invalid_argument for lat outside [-90, 90], non-finite input or a
/// level outside 0..kMaxLevel.
TileKey LocateTile(const Body& body, const Mapping& mapping, double lat, double lon, int level);

/// Layout of a stored tile image (coords.h, step 8).
struct TileLayout {
  int tile_size = 256;  ///< N, interior pixels per side (>= 1)
  int border = 1;       ///< B, border pixels on each side (>= 0)
};

/// A place located in a tile image.
struct PixelLocation {
  /// The tile holding the place.
  TileKey tile;
  /// Continuous pixel position in the stored (N + 2B)^2 image, pixel-is-area:
  /// px = (s 2^L - x) N + B, py = (t 2^L - y) N + B, in [B, N + B].
  double px = 0, py = 0;
};

/// Steps 1 -> 8: the tile and pixel position of geodetic (lat, lon) degrees.
/// Throws std::invalid_argument as LocateTile does, or for tile_size < 1 or
/// border < 0.
PixelLocation LocatePixel(const Body& body, const Mapping& mapping, double lat, double lon,
                          int level, const TileLayout& layout = {});

// ---------------------------------------------------------------------------
// Tile geometry.

/// The tile's extent in adjusted coordinates: u' in [u_min, u_max], v' in
/// [v_min, v_max] (v_max is the top edge).
struct TileUVBounds {
  Face face;                          ///< the tile's face
  double u_min, u_max, v_min, v_max;  ///< in [-1, 1]
};
/// The (u', v') extent of `tile` (exact: dyadic fractions).
TileUVBounds GetTileUVBounds(const TileKey& tile);

/// The unit directions of the tile's corners, in TileCorner order (top-left,
/// top-right, bottom-right, bottom-left in image terms).
std::array<Vec3, 4> TileCornerDirections(const TileKey& tile, const Mapping& mapping);
/// The geodetic (lat, lon) of the tile's corners in degrees, in TileCorner
/// order (top-left, top-right, bottom-right, bottom-left in image terms).
std::array<LatLon, 4> TileCorners(const Body& body, const Mapping& mapping, const TileKey& tile);
/// The geodetic (lat, lon) in degrees of the tile's centre: the image of the
/// centre of its (u', v') square.
LatLon TileCenter(const Body& body, const Mapping& mapping, const TileKey& tile);

/// The area in m^2 of the part of the body's surface whose geocentric
/// directions fall in the tile (bounded by the tile's curved edges). It is
/// the integral over the tile's (u', v') square of |dX/du' x dX/dv'|, X the
/// surface point, with exact derivatives (dual numbers) and 10 x 10
/// Gauss-Legendre points on each of the tile's sub-squares at level
/// max(level, 3) (for qsc, squares on a face diagonal, where it is not
/// differentiable, are split into two triangles). Relative error about
/// 1e-12 (tested: 1e-12 against the closed form for gnomonic tiles on a
/// sphere, qsc's equal areas to 1e-10, the tiles of each level summing to
/// the body's area to 1e-10, and GeographicLib's geodesic polygon area).
double TileArea(const Body& body, const Mapping& mapping, const TileKey& tile);

// ---------------------------------------------------------------------------
// Coverings.

/// A geodetic latitude/longitude rectangle, degrees: lat in [lat_min,
/// lat_max] and lon from lon_min eastwards to lon_max. lon_min > lon_max
/// crosses the antimeridian (e.g. 170 .. -170); lon_min = -180, lon_max =
/// 180 is every longitude. Bounds are closed.
struct LatLonRect {
  double lat_min = -90, lat_max = 90;    ///< degrees, lat_min <= lat_max
  double lon_min = -180, lon_max = 180;  ///< degrees, any finite values
};

/// The directions within `radius` degrees (in (0, 180]) of the geocentric
/// direction of `center` (geodetic degrees): on a sphere, the points within
/// great-circle distance R * radius (radians) of the centre.
struct SphericalCap {
  LatLon center;      ///< geodetic degrees
  double radius = 1;  ///< angle from the centre's direction, degrees, (0, 180]
};

/// The tiles at `level` that intersect `rect`, sorted by id. Every tile that
/// meets the rectangle is returned (a superset of the region), and only
/// those: each returned tile comes within 1e-9 degrees of it. Throws
/// std::invalid_argument for an invalid rectangle or level, and
/// std::length_error when more than `max_tiles` tiles would be returned.
std::vector<TileKey> TilesCoveringRect(const Body& body, const Mapping& mapping,
                                       const LatLonRect& rect, int level,
                                       std::size_t max_tiles = 1000000);
/// The tiles at `level` that intersect `cap`, sorted by id; otherwise as
/// TilesCoveringRect.
std::vector<TileKey> TilesCoveringCap(const Body& body, const Mapping& mapping,
                                      const SphericalCap& cap, int level,
                                      std::size_t max_tiles = 1000000);

}  // namespace planet
