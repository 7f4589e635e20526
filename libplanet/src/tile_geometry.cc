#include "planet/tile_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace planet {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

Vec3 Add(const Vec3& a, const Vec3& b, double k) { return {a.x + k * b.x, a.y + k * b.y, a.z + k * b.z}; }
double Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

void CheckLayout(const TileLayout& layout) {
  if (layout.tile_size < 1 || layout.border < 0) {
    throw std::invalid_argument("tile layout " + std::to_string(layout.tile_size) + "+2x" +
                                std::to_string(layout.border) + " is empty");
  }
}

void CheckScale(double value, const char* what) {
  if (!(value >= 0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string(what) + " " + std::to_string(value) +
                                " is not a finite number >= 0");
  }
}

// A point exactly on a face edge folded onto the neighbouring face across
// that edge (across u' when `across_u`): UnfoldAdjusted's fold at depth 0,
// exact, since every term is 0, +-1 or the along-edge coordinate.
FaceUV<double> FoldAcrossEdge(Face face, double u, double v, bool across_u) {
  const FaceFrame f = GetFaceFrame(face);
  const double w = across_u ? u : v;
  const Vec3 out = across_u ? f.u_axis : f.v_axis;
  const Vec3 n = {w * out.x, w * out.y, w * out.z};  // the neighbour's normal
  const Vec3 along = across_u ? f.v_axis : f.u_axis;
  const double a = across_u ? v : u;
  const Vec3 p = {n.x + f.normal.x + a * along.x, n.y + f.normal.y + a * along.y,
                  n.z + f.normal.z + a * along.z};
  const Face next = DirectionToFace(n);
  const FaceFrame g = GetFaceFrame(next);
  return {next, Dot(p, g.u_axis), Dot(p, g.v_axis)};
}

// A point on a face edge (|u'| or |v'| = 1) in the representation of the
// lowest-numbered face that holds it (two faces on an edge, three at a cube
// corner), so that the tiles of every face compute its direction with the
// same arithmetic: shared edge vertices are bit-identical across cube edges.
FaceUV<double> CanonicalEdgePoint(Face face, double u, double v) {
  FaceUV<double> best{face, u, v};
  if (std::fabs(u) == 1) {
    const FaceUV<double> r = FoldAcrossEdge(face, u, v, true);
    if (r.face < best.face) best = r;
  }
  if (std::fabs(v) == 1) {
    const FaceUV<double> r = FoldAcrossEdge(face, u, v, false);
    if (r.face < best.face) best = r;
  }
  return best;
}

// The surface points (height 0) and unit geodetic normals of a tile's
// lattice, rows top to bottom, into `surface` and `normal` (resized to at
// least side^2; their memory is reused: a fresh page costs more here than
// the arithmetic of the points on it).
void SurfaceLattice(const Body& body, const Mapping& mapping, const TileKey& tile,
                    TileLattice kind, const TileLayout& layout, std::vector<Vec3>& surface,
                    std::vector<Vec3>& normal) {
  CheckLayout(layout);
  const int side = LatticeSide(kind, layout);
  const std::size_t count = static_cast<std::size_t>(side) * side;
  if (surface.size() < count) surface.resize(count);
  if (normal.size() < count) normal.resize(count);
  const int n = layout.tile_size;
  // Lattice index i is at image coordinate s = (x N + i + offset) / (N 2^L):
  // exact (a dyadic fraction), so neighbouring tiles meet on the same bits.
  const double offset = kind == TileLattice::kPixelCentres ? 0.5 - layout.border : 0.0;
  const double scale = std::ldexp(1.0 / n, -tile.level());
  const double x0 = static_cast<double>(tile.x()) * n + offset;
  const double y0 = static_cast<double>(tile.y()) * n + offset;
  const Face face = tile.face();
  thread_local std::vector<double> au, av, su, sv;
  au.resize(side);
  av.resize(side);
  su.resize(side);
  sv.resize(side);
  for (int j = 0; j < side; ++j) {
    const double v = 1.0 - 2.0 * ((y0 + j) * scale);
    // Points inside the face's square go through the mapping in one batch;
    // those on or past its edges one by one (folded, canonical).
    for (int i = 0; i < side; ++i) {
      au[i] = 2.0 * ((x0 + i) * scale) - 1.0;
      av[i] = v;
    }
    mapping.InverseBatch(au.data(), av.data(), su.data(), sv.data(), static_cast<std::size_t>(side));
    for (int i = 0; i < side; ++i) {
      Face f = face;
      double u = su[i], w = sv[i];
      if (!(std::fabs(au[i]) < 1 && std::fabs(av[i]) < 1)) {
        FaceUV<double> p = UnfoldAdjusted(face, au[i], av[i]);
        if (std::fabs(p.u) == 1 || std::fabs(p.v) == 1) p = CanonicalEdgePoint(p.face, p.u, p.v);
        const UV<double> s = mapping.Inverse(p.u, p.v);
        f = p.face;
        u = s.u;
        w = s.v;
      }
      const Vec3 p = body.DirectionToSurface(FaceUVToDirectionUnnormalized(f, u, w));
      const std::size_t k = static_cast<std::size_t>(j) * side + i;
      surface[k] = p;
      normal[k] = body.SurfaceNormal(p);
    }
  }
}

}  // namespace

int LatticeSide(TileLattice lattice, const TileLayout& layout) {
  return lattice == TileLattice::kPixelCentres ? layout.tile_size + 2 * layout.border
                                               : layout.tile_size + 1;
}

int TileGrid::RingIndex(int side, int k) {
  const int e = side - 1;  // points per ring side, corners counted once
  if (k < e) return k;                                  // top row, left to right
  if (k < 2 * e) return (k - e) * side + e;             // right column, down
  if (k < 3 * e) return e * side + (e - (k - 2 * e));   // bottom row, right to left
  return (e - (k - 3 * e)) * side;                      // left column, up
}

TileGrid TileSurfaceGrid(const Body& body, const Mapping& mapping, const TileKey& tile,
                         const TileLayout& layout, const TileGridOptions& options) {
  TileGrid g;
  TileSurfaceGrid(body, mapping, tile, layout, options, g);
  return g;
}

void TileSurfaceGrid(const Body& body, const Mapping& mapping, const TileKey& tile,
                     const TileLayout& layout, const TileGridOptions& options, TileGrid& g) {
  CheckScale(options.exaggeration, "exaggeration");
  CheckScale(options.skirt_depth, "skirt depth");
  CheckLayout(layout);
  const int side = LatticeSide(options.lattice, layout);
  const std::size_t count = static_cast<std::size_t>(side) * side;
  if (!options.heights.empty() && options.heights.size() != count) {
    throw std::invalid_argument(std::to_string(options.heights.size()) + " heights for a lattice of " +
                                std::to_string(count) + " points");
  }
  g.side = side;
  const bool skirt = options.skirt_depth > 0 && side > 1;
  const std::size_t ring = skirt ? static_cast<std::size_t>(4) * (side - 1) : 0;
  g.positions.resize(count + ring);
  g.normals.resize(count + ring);
  SurfaceLattice(body, mapping, tile, options.lattice, layout, g.positions, g.normals);
  if (!options.heights.empty() && options.exaggeration != 0) {
    for (std::size_t k = 0; k < count; ++k) {
      const float h = options.heights[k];
      if (!std::isnan(h)) g.positions[k] = Add(g.positions[k], g.normals[k], h * options.exaggeration);
    }
  }
  for (std::size_t r = 0; r < ring; ++r) {
    const std::size_t k = static_cast<std::size_t>(TileGrid::RingIndex(side, static_cast<int>(r)));
    g.positions[count + r] = Add(g.positions[k], g.normals[k], -options.skirt_depth);
    g.normals[count + r] = g.normals[k];
  }
  g.places.clear();
  if (options.places) {
    g.places.resize(count);
    for (std::size_t k = 0; k < count; ++k) {
      const Vec3& nv = g.normals[k];
      // The geodetic place is the normal's: exact at the poles.
      g.places[k] = {std::atan2(nv.z, std::hypot(nv.x, nv.y)) * kRadToDeg,
                     nv.x == 0 && nv.y == 0 ? 0.0 : std::atan2(nv.y, nv.x) * kRadToDeg};
      if (g.places[k].lon >= 180) g.places[k].lon -= 360;
    }
  }
}

std::vector<float> CornerHeights(const TileImage& tile, const TileLayout& layout,
                                 const TileKey& key) {
  CheckLayout(layout);
  const int n = layout.tile_size, b = layout.border, s = n + 2 * b;
  if (b < 1) throw std::invalid_argument("corner heights need a border of at least one pixel");
  if (tile.size != s || tile.channels != 1 ||
      tile.values.size() != static_cast<std::size_t>(s) * s) {
    throw std::invalid_argument("a " + std::to_string(tile.size) + " px, " +
                                std::to_string(tile.channels) + "-channel tile does not fit layout " +
                                std::to_string(n) + "+2x" + std::to_string(b));
  }
  std::vector<float> out(static_cast<std::size_t>(n + 1) * (n + 1));
  const std::uint32_t last = (std::uint32_t{1} << key.level()) - 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      float v[4] = {tile.at(b + i - 1, b + j - 1), tile.at(b + i, b + j - 1),
                    tile.at(b + i - 1, b + j), tile.at(b + i, b + j)};
      // A corner of the tile at a cube corner: the pixel diagonally across
      // it is no tile's (a clamped copy); the three real ones remain.
      const bool left = i == 0 && key.x() == 0, right = i == n && key.x() == last;
      const bool top = j == 0 && key.y() == 0, bottom = j == n && key.y() == last;
      if ((left || right) && (top || bottom)) v[(top ? 0 : 2) + (left ? 0 : 1)] = nan;
      // Summed in sorted order: the neighbour across an edge (rotated across
      // a cube edge) sums the same four values in the same order.
      std::sort(v, v + 4, [](float x, float y) {
        return std::isnan(y) ? !std::isnan(x) : (!std::isnan(x) && x < y);
      });
      double sum = 0;
      int valid = 0;
      for (float x : v) {
        if (std::isnan(x)) continue;
        sum += x;
        ++valid;
      }
      out[static_cast<std::size_t>(j) * (n + 1) + i] =
          valid ? static_cast<float>(sum / valid) : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return out;
}

bool OrientedBox::Contains(const Vec3& p, double tolerance) const {
  const Vec3 d = {p.x - centre.x, p.y - centre.y, p.z - centre.z};
  for (const Vec3& a : half_axes) {
    const double len = std::sqrt(Dot(a, a));
    if (len == 0) {
      continue;
    }
    if (std::fabs(Dot(d, a)) / len > len + tolerance) return false;
  }
  return true;
}

TileBounds ComputeTileBounds(const Body& body, const Mapping& mapping, const TileKey& tile,
                             const TileBoundsOptions& o) {
  CheckScale(o.exaggeration, "exaggeration");
  CheckScale(o.skirt_depth, "skirt depth");
  const double lo_h = std::isnan(o.min_height) ? 0.0 : o.min_height;
  const double hi_h = std::isnan(o.max_height) ? 0.0 : o.max_height;
  if (lo_h > hi_h) {
    throw std::invalid_argument("min height " + std::to_string(lo_h) + " is above max height " +
                                std::to_string(hi_h));
  }
  thread_local std::vector<Vec3> surface, normal;
  SurfaceLattice(body, mapping, tile, o.lattice, o.layout, surface, normal);
  const int side = LatticeSide(o.lattice, o.layout);
  const double lo = lo_h * o.exaggeration, hi = hi_h * o.exaggeration;
  const LatLon c = TileCenter(body, mapping, tile);
  const Body::LocalFrame enu = body.EastNorthUp(c.lat, c.lon);
  const Vec3 axes[3] = {enu.east, enu.north, enu.up};
  double mn[3], mx[3];
  for (int a = 0; a < 3; ++a) {
    mn[a] = std::numeric_limits<double>::infinity();
    mx[a] = -mn[a];
  }
  // Every point the mesh can have: each lattice point at both ends of the
  // height range, and the skirt below the lowest (edge points only).
  auto each_point = [&](auto&& f) {
    for (int j = 0; j < side; ++j) {
      for (int i = 0; i < side; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * side + i;
        f(Add(surface[k], normal[k], lo));
        f(Add(surface[k], normal[k], hi));
        const bool edge = i == 0 || j == 0 || i == side - 1 || j == side - 1;
        if (edge && o.skirt_depth > 0) f(Add(surface[k], normal[k], lo - o.skirt_depth));
      }
    }
  };
  double farthest = 0;
  each_point([&](const Vec3& p) {
    for (int a = 0; a < 3; ++a) {
      const double d = Dot(p, axes[a]);
      mn[a] = std::min(mn[a], d);
      mx[a] = std::max(mx[a], d);
    }
    farthest = std::max(farthest, Dot(p, p));
  });
  // Rounding: the renderer's own evaluation of the same points may differ in
  // the last bits.
  const double slack = 1e-9 * std::sqrt(farthest);
  TileBounds b;
  Vec3 centre{0, 0, 0};
  for (int a = 0; a < 3; ++a) {
    const double mid = 0.5 * (mn[a] + mx[a]);
    centre = Add(centre, axes[a], mid);
    const double half = 0.5 * (mx[a] - mn[a]) + slack;
    b.box.half_axes[a] = {axes[a].x * half, axes[a].y * half, axes[a].z * half};
  }
  b.box.centre = centre;
  double r2 = 0;
  each_point([&](const Vec3& p) {
    const Vec3 d = {p.x - centre.x, p.y - centre.y, p.z - centre.z};
    r2 = std::max(r2, Dot(d, d));
  });
  b.sphere = {centre, std::sqrt(r2) + slack};
  return b;
}

}  // namespace planet
