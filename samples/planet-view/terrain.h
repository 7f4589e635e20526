// planet-view: which tiles to draw, by quadtree level of detail.
//
// Each frame walks the six faces' quadtrees from level 0. A tile is culled
// when its bounding sphere lies outside the view frustum or wholly behind
// the horizon (hidden by the sphere of radius b + the lowest height, which
// every part of the terrain surrounds); otherwise it is split into its four
// children while its screen-space error exceeds the pixel error, and drawn
// when it does not (or at the deepest level of the pyramids).
//
// Bounding volumes are the library's (planet/tile_geometry.h,
// ComputeTileBounds): the sphere and east-north-up box that enclose the
// tile's mesh as the vertex shader draws it (the corners of a G x G grid
// over the tile's square, at any height in the tile's value range, skirts
// included). The frustum culls by the box, the horizon by the sphere; the
// distance that sets the level of detail is from the eye to the sphere. A
// tile's geometric error is the ground size of
// one of its texels (the largest pixel angle of its level times the
// equatorial radius, pyramid.h's MaxPixelAngle), of the finer of the two
// pyramids, or the sag of its mesh's chords below the surface if that is
// larger (meshes coarser than the texels); its screen-space error is that
// size over the distance from the eye to the bounding sphere, in pixels.
//
// A tile is drawn with the data of the deepest resident tile among itself
// and its ancestors in each pyramid (coarser tiles stand in until finer ones
// arrive) and asks for the tile it should have: the ancestor at the
// pyramid's deepest level, or itself.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <glm/glm.hpp>

#include "camera.h"
#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/store.h"
#include "planet/tile_geometry.h"
#include "tile_residency.h"

namespace planet::view {

/// One pyramid as the terrain uses it.
struct TerrainLayer {
  const TileResidency* residency = nullptr;  ///< null: there is no such pyramid
  int max_level = 0;                 ///< the pyramid's deepest level
  int tile_size = 256;               ///< N, interior pixels per tile side
};

/// Settings of the level-of-detail selection.
struct TerrainOptions {
  double pixel_error = 2;    ///< screen-space error allowed, pixels
  double exaggeration = 1;   ///< heights are multiplied by this (>= 0)
  bool skirts = true;        ///< hang skirts from tile edges (see TileDraw::skirt)
  int grid = 32;             ///< quads per tile side of the tile mesh
  std::size_t max_tiles = 4096;  ///< at most this many tiles are drawn
};

/// The data a drawn tile shows from one pyramid.
struct TileData {
  bool present = false;  ///< false: none resident (elevation: height 0)
  TileKey key;           ///< the resident tile (the drawn tile or an ancestor)
  int layer = 0;         ///< its texture layer
};

/// One tile to draw.
struct TileDraw {
  TileKey key;
  TileData elevation, imagery;
  double distance = 0;  ///< eye to the bounding sphere, metres (0 inside it)
  /// Depth of the skirts below the tile's edges, metres: enough to cover
  /// the gap to any neighbour, whatever its level (see terrain.cc).
  double skirt = 0;
};

/// What one selection did.
struct TerrainStats {
  std::size_t visited = 0;         ///< tiles looked at
  std::size_t culled_frustum = 0;  ///< of those, outside the view frustum
  std::size_t culled_horizon = 0;  ///< behind the horizon
  std::size_t drawn = 0;           ///< tiles to draw
  int deepest = 0;                 ///< deepest level drawn
};

/// The tiles of one frame.
struct TerrainSelection {
  std::vector<TileDraw> draws;  ///< front to back
  /// Tiles to load, most wanted first (coarser levels, then nearer tiles).
  std::vector<TileKey> wanted_elevation, wanted_imagery;
  TerrainStats stats;
};

/// The level-of-detail selection over one body and mapping.
class Terrain {
 public:
  /// `lowest_height`: the lowest height (data units, before exaggeration)
  /// anywhere in the elevation pyramid (0 when there is none, or higher).
  Terrain(const Body& body, const Mapping& mapping, double lowest_height,
          const TerrainOptions& options);

  const TerrainOptions& options() const { return options_; }

  /// The tiles to draw from `camera`, with the data resident in the two
  /// pyramids' pools (a layer without residency books is skipped).
  TerrainSelection Select(const Camera& camera, const TerrainLayer& elevation,
                          const TerrainLayer& imagery);

  /// The bounding volumes (ECEF metres) of `tile`'s mesh (options().grid
  /// quads per side) with heights from `min_height` to `max_height` (metres,
  /// exaggerated) along the ellipsoid normals and skirts `skirt` metres
  /// deep; the last few asked for are remembered.
  const TileBounds& Bounds(const TileKey& tile, double min_height, double max_height,
                           double skirt);

  /// Whether the sphere (centre, radius) lies wholly behind the horizon of
  /// the occluding sphere (see the header comment) seen from `eye`.
  bool BehindHorizon(const glm::dvec3& eye, const glm::dvec3& centre, double radius) const;

 private:
  // A tile's volumes for one height range and skirt.
  struct CachedBounds {
    double min_height, max_height, skirt;
    TileBounds bounds;
  };
  // Tiles to load, each once, with their priority (level, distance).
  struct WantList {
    std::vector<std::pair<std::pair<int, double>, TileKey>> tiles;
    std::unordered_set<std::uint64_t> seen;
  };
  void Visit(const TileKey& tile, const Camera& camera, const TerrainLayer& elevation,
             const TerrainLayer& imagery, TerrainSelection& out);
  static void Want(const TileKey& tile, const TerrainLayer& layer, double distance,
                   WantList& wanted);

  Body body_;
  Mapping mapping_;
  TerrainOptions options_;
  double lowest_height_;    // exaggerated, <= 0
  double occluder_radius_;  // b + lowest_height_
  double face_angle_;       // MaxPixelAngle(mapping, 1, 0): a texel is this / (N 2^L)
  double skirt_sag_;        // chord sag of a level-0 mesh quad, metres
  std::unordered_map<std::uint64_t, CachedBounds> bounds_;
  WantList wanted_elevation_, wanted_imagery_;
};

}  // namespace planet::view
