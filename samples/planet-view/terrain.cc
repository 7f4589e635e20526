#include "terrain.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "planet/pyramid.h"

namespace planet::view {

namespace {

glm::dvec3 ToGlm(const Vec3& v) { return {v.x, v.y, v.z}; }

double Angle(const glm::dvec3& a, const glm::dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

}  // namespace

Terrain::Terrain(const Body& body, const Mapping& mapping, double lowest_height,
                 const TerrainOptions& options)
    : body_(body), mapping_(mapping), options_(options) {
  lowest_height_ = std::min(0.0, lowest_height) * options.exaggeration;
  // Every point of the terrain lies at least b + lowest height from the
  // centre: the surface is at least b away and heights move along unit normals.
  occluder_radius_ = body.polar_radius() + lowest_height_;
  face_angle_ = MaxPixelAngle(mapping, 1, 0);
  // A neighbour may be as coarse as level 0: its edge runs along chords of
  // its mesh quads, which sag this far below the surface.
  skirt_sag_ = body.equatorial_radius() * (1 - std::cos(0.5 * face_angle_ / options.grid));
}

const TileBounds& Terrain::Bounds(const TileKey& tile, double min_height, double max_height,
                                  double skirt) {
  auto it = bounds_.find(tile.id());
  if (it != bounds_.end() && it->second.min_height == min_height &&
      it->second.max_height == max_height && it->second.skirt == skirt) {
    return it->second.bounds;
  }
  if (it == bounds_.end() && bounds_.size() > 65536) bounds_.clear();  // bounded; refilled as needed
  TileBoundsOptions o;
  o.lattice = TileLattice::kPixelCorners;  // the mesh's vertices: the grid's corners
  o.layout = {options_.grid, 0};
  o.min_height = min_height;
  o.max_height = max_height;
  o.skirt_depth = skirt;
  CachedBounds& c = bounds_[tile.id()];
  c = {min_height, max_height, skirt, ComputeTileBounds(body_, mapping_, tile, o)};
  return c.bounds;
}

bool Terrain::BehindHorizon(const glm::dvec3& eye, const glm::dvec3& centre,
                            double radius) const {
  // Hidden: inside the cone of rays from the eye that meet the occluder, and
  // beyond the plane of the circle where that cone touches it (every ray of
  // the cone has entered the occluder by then).
  const double r = occluder_radius_;
  const double d = glm::length(eye);
  if (d <= r) return false;
  const glm::dvec3 axis = eye / d;
  if (glm::dot(centre, axis) + radius >= r * r / d) return false;  // in front of the plane
  const glm::dvec3 to_centre = centre - eye;
  const double dist = glm::length(to_centre);
  if (dist <= radius) return false;
  const double off_axis = Angle(to_centre, -axis);
  const double cone = std::asin(r / d);
  return off_axis + std::asin(radius / dist) < cone;
}

void Terrain::Want(const TileKey& tile, const TerrainLayer& layer, double distance,
                   WantList& wanted) {
  const ResidentTile* resident = layer.residency->FindDeepest(tile, layer.max_level);
  const int have = resident ? resident->key.level() : -1;
  // The deepest tile on the path that the pyramid may have and that is not
  // resident yet (a regional pyramid lacks some: then a coarser one).
  for (int level = std::min(tile.level(), layer.max_level); level > have; --level) {
    const TileKey want = tile.parent(level);
    if (layer.residency->IsAbsent(want)) continue;
    if (wanted.seen.insert(want.id()).second) wanted.tiles.push_back({{level, distance}, want});
    return;
  }
}

TerrainSelection Terrain::Select(const Camera& camera, const TerrainLayer& elevation,
                                 const TerrainLayer& imagery) {
  TerrainSelection out;
  wanted_elevation_ = {};
  wanted_imagery_ = {};
  for (Face face = 0; face < kFaceCount; ++face) {
    Visit(TileKey(face, 0, 0, 0), camera, elevation, imagery, out);
  }
  std::sort(out.draws.begin(), out.draws.end(),
            [](const TileDraw& x, const TileDraw& y) { return x.distance < y.distance; });
  auto order = [](WantList& w, std::vector<TileKey>& keys) {
    std::sort(w.tiles.begin(), w.tiles.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [priority, key] : w.tiles) keys.push_back(key);
  };
  order(wanted_elevation_, out.wanted_elevation);
  order(wanted_imagery_, out.wanted_imagery);
  out.stats.drawn = out.draws.size();
  return out;
}

void Terrain::Visit(const TileKey& tile, const Camera& camera, const TerrainLayer& elevation,
                    const TerrainLayer& imagery, TerrainSelection& out) {
  ++out.stats.visited;
  const ResidentTile* height_data =
      elevation.residency ? elevation.residency->FindDeepest(tile, elevation.max_level) : nullptr;
  double min_height = 0, max_height = 0;
  if (height_data && !std::isnan(height_data->range.min)) {
    min_height = height_data->range.min * options_.exaggeration;
    max_height = height_data->range.max * options_.exaggeration;
  }
  // The neighbour's edge can lie anywhere from the lowest height of all
  // below this tile's highest point, and its chords sag below the surface.
  const double skirt = options_.skirts ? (max_height - lowest_height_) + skirt_sag_ : 0;
  const TileBounds& bounds = Bounds(tile, min_height, max_height, skirt);
  const glm::dvec3 box_centre = ToGlm(bounds.box.centre);
  std::array<glm::dvec3, 3> half;
  for (int a = 0; a < 3; ++a) half[a] = ToGlm(bounds.box.half_axes[a]);
  for (const Plane& plane : camera.frustum()) {
    // The box's reach towards the plane's outside.
    double reach = 0;
    for (const glm::dvec3& h : half) reach += std::fabs(glm::dot(plane.normal, h));
    if (plane.Distance(box_centre) < -reach) {
      ++out.stats.culled_frustum;
      return;
    }
  }
  if (BehindHorizon(camera.eye(), ToGlm(bounds.sphere.centre), bounds.sphere.radius)) {
    ++out.stats.culled_horizon;
    return;
  }
  const double distance = std::max(0.0, glm::length(camera.eye() - ToGlm(bounds.sphere.centre)) -
                                             bounds.sphere.radius);

  // The finest texel of the pyramids that reach this level.
  const int level = tile.level();
  const int deepest = std::max(elevation.residency ? elevation.max_level : 0,
                               imagery.residency ? imagery.max_level : 0);
  int texels = 0;
  for (const TerrainLayer* layer : {&elevation, &imagery}) {
    if (layer->residency && level < layer->max_level) texels = std::max(texels, layer->tile_size);
  }
  if (level < deepest && texels > 0 && out.draws.size() + 4 <= options_.max_tiles) {
    // A texel's ground size, or the sag of the mesh's chords below the
    // surface where the mesh is coarser than the texels.
    const double tiles = std::ldexp(1.0, level);
    const double a = body_.equatorial_radius();
    const double error = std::max(face_angle_ / (texels * tiles) * a,
                                  a * (1 - std::cos(0.5 * face_angle_ / (options_.grid * tiles))));
    const double pixels = error / std::max(distance, 1e-3) * camera.PixelsPerRadian();
    if (pixels > options_.pixel_error) {
      for (const TileKey& child : tile.children()) Visit(child, camera, elevation, imagery, out);
      return;
    }
  }

  TileDraw draw;
  draw.key = tile;
  draw.distance = distance;
  if (height_data) draw.elevation = {true, height_data->key, height_data->layer};
  if (imagery.residency) {
    if (const ResidentTile* image = imagery.residency->FindDeepest(tile, imagery.max_level)) {
      draw.imagery = {true, image->key, image->layer};
    }
  }
  draw.skirt = skirt;
  out.draws.push_back(draw);
  out.stats.deepest = std::max(out.stats.deepest, level);
  if (elevation.residency) Want(tile, elevation, distance, wanted_elevation_);
  if (imagery.residency) Want(tile, imagery, distance, wanted_imagery_);
}

}  // namespace planet::view
