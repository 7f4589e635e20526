#include "pyramid_sample.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "byte_lru.h"
#include "srgb.h"

namespace planet {

using detail::LinearToSrgb;
using detail::SrgbToLinear;

PyramidSample InterpolateSample(const PyramidManifest& m, const PixelLocation& location,
                                const TileImage* tile) {
  PyramidSample r;
  r.location = location;
  if (!tile) return r;
  r.present = true;
  const int size = tile->size;
  const double x = r.location.px - 0.5, y = r.location.py - 0.5;
  const int i0 = std::clamp(static_cast<int>(std::floor(x)), 0, size - 2);
  const int j0 = std::clamp(static_cast<int>(std::floor(y)), 0, size - 2);
  const double fx = std::clamp(x - i0, 0.0, 1.0), fy = std::clamp(y - j0, 0.0, 1.0);
  const double w[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
  const int ti[4] = {i0, i0 + 1, i0, i0 + 1}, tj[4] = {j0, j0, j0 + 1, j0 + 1};
  if (m.kind == "elevation") {
    double sum = 0, wsum = 0;
    for (int k = 0; k < 4; ++k) {
      const float v = tile->at(ti[k], tj[k]);
      if (v == v) {
        sum += w[k] * v;
        wsum += w[k];
      }
    }
    r.valid = wsum > 0;
    r.values = {r.valid ? sum / wsum : std::numeric_limits<double>::quiet_NaN()};
    return r;
  }
  double colour[3] = {0, 0, 0}, alpha = 0, wsum = 0;
  for (int k = 0; k < 4; ++k) {
    const double a = tile->at(ti[k], tj[k], 3) / 255.0;
    if (a <= 0) continue;
    wsum += w[k];
    alpha += w[k] * a;
    for (int c = 0; c < 3; ++c) {
      const double code = tile->at(ti[k], tj[k], c) / 255.0;
      colour[c] += w[k] * a * (m.srgb ? SrgbToLinear(code) : code);
    }
  }
  r.valid = wsum > 0;
  r.values.assign(4, 0.0);
  if (r.valid) {
    for (int c = 0; c < 3; ++c) {
      const double lin = alpha > 0 ? colour[c] / alpha : 0;
      r.values[c] = 255.0 * (m.srgb ? LinearToSrgb(lin) : lin);
    }
    r.values[3] = 255.0 * alpha / wsum;
  }
  return r;
}

struct PyramidSampler::Cache {
  explicit Cache(std::size_t tiles) : lru(tiles) {}
  internal::ByteLru<std::uint64_t, TileImage> lru;
};

PyramidSampler::PyramidSampler(const TileStore& store, std::size_t cached_tiles)
    : store_(store),
      body_(store.manifest().GetBody()),
      mapping_(store.manifest().GetMapping()),
      cache_(std::make_unique<Cache>(std::max<std::size_t>(1, cached_tiles))) {}
PyramidSampler::~PyramidSampler() = default;
PyramidSampler::PyramidSampler(PyramidSampler&&) noexcept = default;

PyramidSample SamplePyramid(const TileStore& store, double lat, double lon,
                            std::optional<int> level) {
  return PyramidSampler(store, 1).Sample(lat, lon, level);
}

int SampleLevel(const PyramidManifest& m, std::optional<int> level) {
  const int l = level.value_or(m.max_level);
  if (l < m.min_level || l > m.max_level) {
    throw std::invalid_argument("level " + std::to_string(l) + " is outside the pyramid's " +
                                std::to_string(m.min_level) + ".." + std::to_string(m.max_level));
  }
  return l;
}

PyramidSample PyramidSampler::Sample(double lat, double lon, std::optional<int> level) {
  const PyramidManifest& m = store_.manifest();
  const int l = SampleLevel(m, level);
  PyramidSample r;
  r.location = LocatePixel(body_, mapping_, lat, lon, l, m.format.layout);
  const std::shared_ptr<const TileImage> tile = cache_->lru.GetOrLoad(r.location.tile.id(), [&] {
    std::optional<TileImage> decoded = store_.ReadTile(r.location.tile);
    return std::pair{decoded ? std::make_shared<const TileImage>(std::move(*decoded)) : nullptr,
                     std::size_t{1}};
  });
  return InterpolateSample(m, r.location, tile.get());
}

}  // namespace planet
