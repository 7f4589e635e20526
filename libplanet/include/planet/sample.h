// libplanet: values of a pyramid at places, read one at a time or many
// (the read side: it needs only a TileStore, nothing of the build).
//
// Places are geodetic latitude and longitude in degrees on the pyramid's
// body (coords.h, step 1). Values are bilinear between the four stored pixel
// centres around the place (tile.h, LocatePixel), which always lie within
// one tile thanks to its border, so values are continuous across tile and
// cube-face edges; taps without data are left out and the weights
// renormalised. Elevation comes in the pyramid's data units (its manifest's
// "vertical" says what a height means); imagery as 8-bit codes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/store.h"
#include "planet/tile.h"

namespace planet {

/// The values of one sample: 1 (elevation) or 4 (imagery: R, G, B, alpha),
/// held in place, so that reading a sample allocates nothing. A small
/// container: size(), operator[], at(), begin()/end(), ==.
class SampleValues {
 public:
  static constexpr std::size_t kCapacity = 4;
  using value_type = double;
  using const_iterator = const double*;
  using iterator = double*;

  SampleValues() = default;
  /// The values `list` (at most kCapacity; throws std::length_error beyond).
  SampleValues(std::initializer_list<double> list) {
    if (list.size() > kCapacity) throw std::length_error("a sample holds at most 4 values");
    for (double v : list) v_[n_++] = v;
  }
  /// `n` (<= kCapacity) copies of `value`.
  void assign(std::size_t n, double value) {
    if (n > kCapacity) throw std::length_error("a sample holds at most 4 values");
    n_ = n;
    for (std::size_t k = 0; k < n; ++k) v_[k] = value;
  }
  std::size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  double operator[](std::size_t k) const { return v_[k]; }
  double& operator[](std::size_t k) { return v_[k]; }
  /// The k-th value; throws std::out_of_range for k >= size().
  double at(std::size_t k) const {
    if (k >= n_) throw std::out_of_range("sample value " + std::to_string(k) + " of " + std::to_string(n_));
    return v_[k];
  }
  const double* begin() const { return v_; }
  const double* end() const { return v_ + n_; }
  double* begin() { return v_; }
  double* end() { return v_ + n_; }
  /// Equal sizes and equal values (NaN differs from everything, as double).
  friend bool operator==(const SampleValues& a, const SampleValues& b) {
    if (a.n_ != b.n_) return false;
    for (std::size_t k = 0; k < a.n_; ++k) {
      if (!(a.v_[k] == b.v_[k])) return false;
    }
    return true;
  }

 private:
  double v_[kCapacity] = {0, 0, 0, 0};
  std::size_t n_ = 0;
};

/// A value read from a pyramid at a place.
struct PyramidSample {
  PixelLocation location;      ///< tile and pixel position (border included)
  bool present = false;        ///< the pyramid has the tile
  bool valid = false;          ///< some tap has data
  /// Elevation: one value (data units). Imagery: R, G, B as 8-bit sRGB (or
  /// linear) codes, interpolated in linear light when sRGB, and alpha 0..255.
  SampleValues values;
};

/// Reads values out of a pyramid at many places, keeping the last few
/// decoded tiles (nearby places share them). Not thread-safe: one per
/// thread; the store must outlive it.
class PyramidSampler {
 public:
  /// A sampler of `store`, keeping up to `cached_tiles` decoded tiles.
  /// Throws InputError if the manifest's body or mapping is invalid.
  explicit PyramidSampler(const TileStore& store, std::size_t cached_tiles = 16);
  ~PyramidSampler();
  PyramidSampler(PyramidSampler&&) noexcept;
  PyramidSampler(const PyramidSampler&) = delete;
  PyramidSampler& operator=(const PyramidSampler&) = delete;
  /// The value at geodetic (lat, lon) degrees and `level` (unset: the
  /// maximum): bilinear between the four stored pixel centres around the
  /// place, which lie within one tile thanks to its border (so the result
  /// is continuous across tile and face edges), renormalised over taps with
  /// data. Throws std::invalid_argument for a bad place or a level the
  /// pyramid lacks, InputError for a tile that does not decode.
  PyramidSample Sample(double lat, double lon, std::optional<int> level = std::nullopt);

 private:
  const TileStore& store_;
  Body body_;
  Mapping mapping_;
  // The decoded tiles by id (null: absent), the library's LRU charged one
  // per tile.
  struct Cache;
  std::unique_ptr<Cache> cache_;
};

/// PyramidSampler(store).Sample(lat, lon, level), for one-off reads.
PyramidSample SamplePyramid(const TileStore& store, double lat, double lon,
                            std::optional<int> level = std::nullopt);

}  // namespace planet
