// The geometry of a pyramid: where a tile's border pixels come from, the
// angle a level's pixels cover, the level that matches an input.
#include <algorithm>
#include <cmath>

#include "planet/pyramid.h"

namespace planet {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

BorderSource BorderSourcePixel(const TileKey& tile, const TileLayout& layout, int i, int j) {
  const int n = layout.tile_size, b = layout.border;
  // Where the pixel lies in a tile of the same face (the tile itself, or one
  // of the eight around it), the same place a tile over: what the unfolding
  // below gives there (pixel centres never lie on a face edge), without it.
  const int dx = i < b ? -1 : i >= n + b ? 1 : 0, dy = j < b ? -1 : j >= n + b ? 1 : 0;
  const std::int64_t tx0 = std::int64_t{tile.x()} + dx, ty0 = std::int64_t{tile.y()} + dy;
  const std::int64_t side = tile.tiles_per_side();
  if (tx0 >= 0 && ty0 >= 0 && tx0 < side && ty0 < side) {
    BorderSource r;
    r.source = TileKey(tile.face(), tile.level(), static_cast<std::uint32_t>(tx0),
                       static_cast<std::uint32_t>(ty0));
    r.x = i - b - dx * n;
    r.y = j - b - dy * n;
    return r;
  }
  const double tiles = static_cast<double>(tile.tiles_per_side());
  // Exact: dyadic fractions throughout (n is a power of two).
  const double s = (tile.x() + (i + 0.5 - b) / n) / tiles;
  const double t = (tile.y() + (j + 0.5 - b) / n) / tiles;
  const FaceUV<double> p = UnfoldAdjusted(tile.face(), SToU(s), TToV(t));
  const double fs_ = UToS(p.u) * tiles, ft = VToT(p.v) * tiles;
  const std::uint32_t last = tile.tiles_per_side() - 1;
  const auto tx = static_cast<std::uint32_t>(std::clamp(std::floor(fs_), 0.0, double(last)));
  const auto ty = static_cast<std::uint32_t>(std::clamp(std::floor(ft), 0.0, double(last)));
  BorderSource r;
  r.source = TileKey(p.face, tile.level(), tx, ty);
  r.x = std::clamp(static_cast<int>(std::floor((fs_ - tx) * n)), 0, n - 1);
  r.y = std::clamp(static_cast<int>(std::floor((ft - ty) * n)), 0, n - 1);
  return r;
}

double MaxPixelAngle(const Mapping& mapping, int tile_size, int level) {
  // Angle per unit of u' (or v'), by central differences over a grid on one
  // face: every face is alike.
  static constexpr int kGrid = 64;
  const double h = 1e-5;
  auto dir = [&](double u, double v) {
    const UV<double> st = mapping.Inverse(std::clamp(u, -1.0, 1.0), std::clamp(v, -1.0, 1.0));
    return FaceUVToDirection(0, st.u, st.v);
  };
  auto angle = [](const Vec3& a, const Vec3& b) {
    const Vec3 c{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return std::atan2(std::sqrt(c.x * c.x + c.y * c.y + c.z * c.z),
                      a.x * b.x + a.y * b.y + a.z * b.z);
  };
  double stretch = 0;
  for (int a = 0; a <= kGrid; ++a) {
    for (int c = 0; c <= kGrid; ++c) {
      const double u = std::clamp(-1 + 2.0 * a / kGrid, -1 + h, 1 - h);
      const double v = std::clamp(-1 + 2.0 * c / kGrid, -1 + h, 1 - h);
      stretch = std::max(stretch, angle(dir(u - h, v), dir(u + h, v)) / (2 * h));
      stretch = std::max(stretch, angle(dir(u, v - h), dir(u, v + h)) / (2 * h));
    }
  }
  return stretch * 2.0 / (static_cast<double>(tile_size) * std::ldexp(1.0, level));
}

int ChooseMaxLevel(const GeoReference& geo, const Mapping& mapping, int tile_size) {
  const double input = std::min(geo.lat_step, geo.lon_step) * kPi / 180.0;
  const double level0 = MaxPixelAngle(mapping, tile_size, 0);
  for (int level = 0; level < 20; ++level) {
    if (level0 / std::ldexp(1.0, level) <= input * (1 + 1e-9)) return level;
  }
  return 20;
}

std::vector<std::vector<TileKey>> PyramidTiles(const Body& body, const Mapping& mapping,
                                               const Extent& extent, bool global, int max_level) {
  std::vector<std::vector<TileKey>> tiles(max_level + 1);
  auto& top = tiles[max_level];
  if (global) {
    const std::uint32_t n = std::uint32_t{1} << max_level;
    top.reserve(std::size_t(6) * n * n);
    for (Face f = 0; f < kFaceCount; ++f) {
      for (std::uint32_t y = 0; y < n; ++y) {
        for (std::uint32_t x = 0; x < n; ++x) top.emplace_back(f, max_level, x, y);
      }
    }
    std::sort(top.begin(), top.end());
  } else {
    LatLonRect rect;
    rect.lat_min = std::max(-90.0, extent.south);
    rect.lat_max = std::min(90.0, extent.north);
    if (extent.east - extent.west < 360) {
      rect.lon_min = WrapLongitude(extent.west);
      rect.lon_max = WrapLongitude(extent.east);
      if (rect.lon_max == -180 && extent.east > extent.west) rect.lon_max = 180;
    }
    top = TilesCoveringRect(body, mapping, rect, max_level, std::size_t(1) << 26);
  }
  for (int level = max_level - 1; level >= 0; --level) {
    std::vector<TileKey>& out = tiles[level];
    for (const TileKey& t : tiles[level + 1]) {
      const TileKey p = t.parent();
      if (out.empty() || !(out.back() == p)) out.push_back(p);
    }
    // Sorted children give sorted parents: a tile's descendants' ids form
    // one contiguous range around its own.
  }
  return tiles;
}

}  // namespace planet
