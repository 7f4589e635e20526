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

const Terrain::Samples& Terrain::TileSamples(const TileKey& tile) {
  if (auto it = samples_.find(tile.id()); it != samples_.end()) return it->second;
  if (samples_.size() > 65536) samples_.clear();  // bounded memory; refilled as needed
  Samples s;
  const TileUVBounds b = GetTileUVBounds(tile);
  std::array<glm::dvec3, Samples::kSide * Samples::kSide> dir;
  const double a2 = body_.equatorial_radius() * body_.equatorial_radius();
  const double b2 = body_.polar_radius() * body_.polar_radius();
  for (int j = 0; j < Samples::kSide; ++j) {
    for (int i = 0; i < Samples::kSide; ++i) {
      const double f = static_cast<double>(i) / (Samples::kSide - 1);
      const double g = static_cast<double>(j) / (Samples::kSide - 1);
      const UV<double> uv =
          mapping_.Inverse(b.u_min + f * (b.u_max - b.u_min), b.v_max - g * (b.v_max - b.v_min));
      const glm::dvec3 d = ToGlm(FaceUVToDirection(b.face, uv.u, uv.v));
      const glm::dvec3 p = ToGlm(body_.DirectionToSurface({d.x, d.y, d.z}));
      const int k = j * Samples::kSide + i;
      dir[k] = d;
      s.surface[k] = p;
      s.normal[k] = glm::normalize(glm::dvec3(p.x / a2, p.y / a2, p.z / b2));
    }
  }
  double widest = 0;
  for (int j = 0; j + 1 < Samples::kSide; ++j) {
    for (int i = 0; i + 1 < Samples::kSide; ++i) {
      const int k = j * Samples::kSide + i;
      widest = std::max({widest, Angle(dir[k], dir[k + Samples::kSide + 1]),
                         Angle(dir[k + 1], dir[k + Samples::kSide])});
    }
  }
  s.bulge = 1 / std::cos(widest) - 1;
  return samples_.emplace(tile.id(), s).first->second;
}

std::pair<glm::dvec3, double> Terrain::BoundingSphere(const TileKey& tile, double min_height,
                                                      double max_height) {
  const Samples& s = TileSamples(tile);
  glm::dvec3 lo(1e300), hi(-1e300);
  std::array<glm::dvec3, 2 * Samples::kSide * Samples::kSide> points;
  double outer = 0;
  for (std::size_t k = 0; k < s.surface.size(); ++k) {
    points[2 * k] = s.surface[k] + min_height * s.normal[k];
    points[2 * k + 1] = s.surface[k] + max_height * s.normal[k];
    outer = std::max({outer, glm::length(points[2 * k]), glm::length(points[2 * k + 1])});
  }
  for (const glm::dvec3& p : points) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::dvec3 centre = 0.5 * (lo + hi);
  double radius = 0;
  for (const glm::dvec3& p : points) radius = std::max(radius, glm::length(p - centre));
  // Between samples the surface bulges outwards by at most this much.
  return {centre, radius + outer * s.bulge};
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
  const auto [centre, radius] = BoundingSphere(tile, min_height, max_height);
  for (const Plane& plane : camera.frustum()) {
    if (plane.Distance(centre) < -radius) {
      ++out.stats.culled_frustum;
      return;
    }
  }
  if (BehindHorizon(camera.eye(), centre, radius)) {
    ++out.stats.culled_horizon;
    return;
  }
  const double distance = std::max(0.0, glm::length(camera.eye() - centre) - radius);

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
  // The neighbour's edge can lie anywhere from the lowest height of all
  // below this tile's highest point, and its chords sag below the surface.
  draw.skirt = options_.skirts ? (max_height - lowest_height_) + skirt_sag_ : 0;
  out.draws.push_back(draw);
  out.stats.deepest = std::max(out.stats.deepest, level);
  if (elevation.residency) Want(tile, elevation, distance, wanted_elevation_);
  if (imagery.residency) Want(tile, imagery, distance, wanted_imagery_);
}

}  // namespace planet::view
