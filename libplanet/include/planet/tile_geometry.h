// libplanet: where a tile's points lie in space, for meshes and culling (the
// read side: a renderer, a 3D Tiles export and Python use the same).
//
// A tile's points are a lattice over its (u', v') square (coords.h, step 5;
// docs/formats.md, "Conventions"): either the centres of its stored pixels,
// where the samples are, or the corners of its interior pixels, whose outer
// rows lie on the tile's edges. Each point's direction comes from its
// adjusted (u', v') through the mapping's inverse and the face frame
// (steps 5 -> 3; points past a face edge are folded onto the neighbouring
// face, UnfoldAdjusted), its surface point is where that ray meets the
// ellipsoid (Body::DirectionToSurface), and a height moves it along the
// ellipsoid's normal there (geodetic up). Heights are metres above the
// ellipsoid: a pyramid whose manifest says "vertical": "geoid" (or
// "unspecified") holds heights above something else, which the caller
// converts first (vertical.h) or accepts as an approximation.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/store.h"
#include "planet/tile.h"

namespace planet {

/// The points of a tile that a lattice holds.
enum class TileLattice : std::uint8_t {
  /// The centres of the stored image's S x S pixels (S = N + 2B): where a
  /// tile's samples are. Border centres past a face edge lie on the
  /// neighbouring face.
  kPixelCentres,
  /// The (N + 1) x (N + 1) corners of the interior pixels: the first and
  /// last rows and columns lie on the tile's edges, where the corner
  /// lattices of neighbouring tiles of the same level meet.
  kPixelCorners,
};

/// Points per side of `lattice` for `layout`: N + 2B or N + 1.
int LatticeSide(TileLattice lattice, const TileLayout& layout);

/// How TileSurfaceGrid places points.
struct TileGridOptions {
  TileLattice lattice = TileLattice::kPixelCentres;
  /// Heights above the ellipsoid (metres), one per lattice point, rows top
  /// to bottom; empty: 0 everywhere. NaN (no data) counts as 0.
  std::span<const float> heights;
  /// Heights are multiplied by this (>= 0).
  double exaggeration = 1;
  /// When > 0: a skirt, a copy of the lattice's outer ring with each point
  /// this many metres below its edge point, along that point's normal (so
  /// that tiles of different levels show no crack between them).
  double skirt_depth = 0;
  /// Also fill TileGrid::places (two atan2 per point).
  bool places = false;
};

/// A tile's points in space.
struct TileGrid {
  int side = 0;  ///< points per side of the lattice
  /// ECEF metres: the side^2 lattice points (row-major, top row first);
  /// with a skirt, then its 4 (side - 1) points, the outer ring clockwise
  /// from the top-left corner (top row left to right, right column down,
  /// bottom row right to left, left column up): RingIndex gives each one's
  /// lattice point.
  std::vector<Vec3> positions;
  /// The unit geodetic normal (ECEF axes) at each point; a skirt point has
  /// its edge point's.
  std::vector<Vec3> normals;
  /// Geodetic degrees of each lattice point (TileGridOptions::places;
  /// skirt points omitted: they share their edge point's).
  std::vector<LatLon> places;

  /// The lattice index (j * side + i) of the k-th point of the outer ring.
  static int RingIndex(int side, int k);
};

/// The points of `tile`'s lattice on `body` with cube mapping `mapping` and
/// tile layout `layout`, at the given heights (see the header comment).
/// Throws std::invalid_argument for heights of the wrong count, a negative
/// or non-finite exaggeration or skirt depth, or an empty layout.
TileGrid TileSurfaceGrid(const Body& body, const Mapping& mapping, const TileKey& tile,
                         const TileLayout& layout, const TileGridOptions& options = {});
/// The same into `grid`, reusing its memory: for a renderer or an exporter
/// that makes tile after tile (fresh memory costs more than the points).
void TileSurfaceGrid(const Body& body, const Mapping& mapping, const TileKey& tile,
                     const TileLayout& layout, const TileGridOptions& options, TileGrid& grid);

/// The heights of the kPixelCorners lattice of `key`'s decoded elevation
/// tile (S x S stored pixels, border B >= 1): at each corner the mean of
/// the four pixel centres around it (the bilinear value there) over those
/// with data, NaN where none has; at a cube corner, where only three tiles
/// meet and the fourth pixel is a clamped copy, the mean of the three
/// genuine ones. Two tiles of a level that share an edge give bit-identical
/// heights along it (their borders hold the same samples), across cube
/// edges and corners too. Throws std::invalid_argument for an image that
/// does not fit `layout` or a layout without a border.
std::vector<float> CornerHeights(const TileImage& tile, const TileLayout& layout,
                                 const TileKey& key);

/// A bounding sphere, ECEF metres.
struct BoundingSphere {
  Vec3 centre;
  double radius = 0;
};

/// An oriented box, ECEF metres: its centre and three mutually orthogonal
/// half-axes, whose lengths are its half-extents (3D Tiles' "box": centre,
/// then the x, y and z half-axes).
struct OrientedBox {
  Vec3 centre;
  std::array<Vec3, 3> half_axes;
  /// Whether `p` lies inside or on the box, within `tolerance` metres.
  bool Contains(const Vec3& p, double tolerance = 0) const;
};

/// What TileBounds encloses: every point TileSurfaceGrid can give for the
/// tile with this lattice and layout, at any heights within
/// [min_height, max_height] (times the exaggeration), and the skirt.
struct TileBoundsOptions {
  TileLattice lattice = TileLattice::kPixelCorners;
  TileLayout layout{256, 1};
  /// The range of the heights the mesh uses, metres (the tile's value
  /// range; NaN: 0). min_height <= max_height.
  double min_height = 0, max_height = 0;
  double exaggeration = 1;
  double skirt_depth = 0;
};

/// Bounding volumes of a tile's mesh.
struct TileBounds {
  BoundingSphere sphere;
  /// Aligned with the east-north-up frame at the tile's centre: half_axes
  /// are east, north, up.
  OrientedBox box;
};

/// Volumes that enclose every triangle a renderer draws between the tile's
/// points (TileSurfaceGrid with options.lattice and options.layout) at any
/// heights in the range, skirts included: both contain every such point at
/// both ends of its height range and at the skirt's depth below the lowest,
/// so, being convex, every triangle and quad between them. Computed from
/// those points exactly (positions as TileSurfaceGrid computes them), then
/// widened by 1e-9 of their distance from the centre of the body for
/// rounding. Throws std::invalid_argument for min_height > max_height or a
/// negative exaggeration or skirt depth.
TileBounds ComputeTileBounds(const Body& body, const Mapping& mapping, const TileKey& tile,
                             const TileBoundsOptions& options);

}  // namespace planet
