// The sample places shared by the tile benchmarks (tile_bench.cc) and the S2
// comparison (s2_compare.cc): uniform on the sphere, fixed seed.
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

namespace planet::bench {

/// Number of sample places; a power of two (the loops wrap with a mask).
inline constexpr int kPlaces = 4096;

struct Place {
  double lat, lon;  // degrees
};

/// kPlaces places uniform in area (lat = asin(z), z uniform in [-1, 1]).
inline const std::vector<Place>& Places() {
  static const std::vector<Place> places = [] {
    std::vector<Place> p(kPlaces);
    unsigned s = 2463534242u;
    auto next = [&s] {
      s ^= s << 13;
      s ^= s >> 17;
      s ^= s << 5;
      return (s >> 8) / double(1u << 24);
    };
    for (Place& x : p) {
      x.lat = std::asin(2 * next() - 1) * 180 / std::numbers::pi;
      x.lon = 360 * next() - 180;
    }
    return p;
  }();
  return places;
}

/// Registers the S2 benchmarks (s2_compare.cc, its own translation unit).
void RegisterS2Benchmarks();

}  // namespace planet::bench
