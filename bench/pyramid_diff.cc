// pyramid_diff A B: compares two pyramids of the same format tile by tile.
// Prints, per level, the tiles present in both, how many are byte-identical,
// the share of stored samples that are equal, the largest absolute
// difference of decoded values where both have data, and the samples valid
// in one but not the other (gaps). Exit 0 when the
// tile sets agree, 1 otherwise.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "planet/store.h"
#include "planet/tile.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: pyramid_diff PYRAMID_A PYRAMID_B\n");
    return 2;
  }
  try {
    const auto a = planet::TileStore::Open(argv[1]);
    const auto b = planet::TileStore::Open(argv[2]);
    const planet::PyramidManifest& ma = a->manifest();
    const int top = std::min(ma.max_level, b->manifest().max_level);
    bool same_sets = ma.max_level == b->manifest().max_level;
    std::printf("level  tiles  identical  equal_samples  max_abs_diff  valid_in_one_only\n");
    for (int level = 0; level <= top; ++level) {
      const auto ia = a->TileIds(level), ib = b->TileIds(level);
      same_sets = same_sets && ia == ib;
      std::size_t both = 0, identical = 0, gaps = 0, samples = 0, equal = 0;
      double max_diff = 0;
      std::string worst;
      for (const std::uint64_t id : ia) {
        if (!std::binary_search(ib.begin(), ib.end(), id)) continue;
        ++both;
        const planet::TileKey key = planet::TileKey::FromId(id);
        const auto ba = a->ReadBytes(key), bb = b->ReadBytes(key);
        if (ba == bb) {
          ++identical;
          samples += ma.format.sample_count();
          equal += ma.format.sample_count();
          continue;
        }
        const auto ta = a->ReadTile(key), tb = b->ReadTile(key);
        for (std::size_t k = 0; k < ta->values.size(); ++k) {
          const float x = ta->values[k], y = tb->values[k];
          ++samples;
          equal += (x == y) || (x != x && y != y);
          if ((x == x) != (y == y)) {
            ++gaps;
          } else if (x == x) {
            if (std::fabs(x - y) > max_diff) {
              max_diff = std::fabs(x - y);
              const int size = ta->size, ch = ta->channels;
              const std::size_t px = k / ch;
              const int bd = ma.format.layout.border, n = ma.format.layout.tile_size;
              const double tiles = key.tiles_per_side();
              const double ps = (key.x() + (static_cast<double>(px % size) + 0.5 - bd) / n) / tiles;
              const double pt = (key.y() + (static_cast<double>(px / size) + 0.5 - bd) / n) / tiles;
              const planet::FaceUV<double> uv =
                  planet::UnfoldAdjusted(key.face(), planet::SToU(ps), planet::TToV(pt));
              const planet::LatLon ll = planet::FaceUVToLatLon(ma.GetBody(), ma.GetMapping(), uv);
              char where[96];
              std::snprintf(where, sizeof where, " (lat %.4f, lon %.4f): %g vs %g", ll.lat, ll.lon,
                            x, y);
              worst = key.ToString() + " pixel (" + std::to_string(px % size) + ", " +
                      std::to_string(px / size) + ")" + where;
            }
          }
        }
      }
      std::printf("%5d  %5zu  %9zu  %12.4f%%  %12.6g  %zu%s%s\n", level, both, identical,
                  samples ? 100.0 * static_cast<double>(equal) / static_cast<double>(samples) : 100.0,
                  max_diff, gaps,
                  worst.empty() ? "" : "  at ", worst.c_str());
    }
    std::printf("tile sets %s\n", same_sets ? "agree" : "differ");
    return same_sets ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pyramid_diff: %s\n", e.what());
    return 2;
  }
}
