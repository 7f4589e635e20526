// planet-view: loading tiles in the background.
//
// Worker threads read tiles from a TileSource and decode them
// (planet::DecodeTile) into what the GPU takes: float32 elevation or RGBA8
// imagery, with the elevation tile's value range computed from the decoded
// values (so a source that only has bytes, such as HTTP, gives the same
// ranges as a local store). The render thread says each frame which tiles it
// wants, most wanted first (SetWanted replaces the queue: tiles no longer in
// view are dropped before they are read), and takes the finished ones.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_set>
#include <vector>

#include "planet/store.h"
#include "planet/tile.h"
#include "tile_source.h"

namespace planet::view {

/// One tile read and decoded by the loader.
struct LoadedTile {
  TileKey key;
  bool present = false;  ///< false: the pyramid has no such tile
  /// Non-empty when the tile could not be read or decoded (then not present).
  std::string error;
  std::vector<float> elevation;     ///< elevation: S x S values, rows top down, NaN = no data
  std::vector<std::uint8_t> rgba;   ///< imagery: S x S x 4 codes
  /// Elevation: min/max of the values, widened to 0 when some are missing
  /// (drawn at height 0 where no tap has data); imagery: NaN.
  TileValueRange range;
  std::size_t stored_bytes = 0;     ///< bytes read from the source
};

/// Counters of a loader's work since it started.
struct LoaderStats {
  std::uint64_t loaded = 0;     ///< tiles read and decoded (present ones)
  std::uint64_t absent = 0;     ///< tiles the pyramid lacks
  std::uint64_t failed = 0;     ///< tiles that could not be read or decoded
  std::uint64_t bytes = 0;      ///< stored bytes read
  double busy_seconds = 0;      ///< thread-seconds spent reading and decoding
};

/// Background reader of one TileSource's tiles.
class TileLoader {
 public:
  /// Starts `threads` >= 1 workers reading from `source` (which must outlive
  /// the loader).
  TileLoader(const TileSource& source, int threads);
  /// Stops the workers (tiles being read are finished, queued ones dropped).
  ~TileLoader();
  TileLoader(const TileLoader&) = delete;
  TileLoader& operator=(const TileLoader&) = delete;

  /// Replaces the queue of tiles to read with `wanted`, most wanted first.
  /// Tiles being read or finished but not yet taken are skipped.
  void SetWanted(const std::vector<TileKey>& wanted);
  /// Takes up to `max` finished tiles, in the order they finished.
  std::vector<LoadedTile> TakeFinished(std::size_t max);
  /// Blocks until a finished tile is waiting or nothing is queued or being
  /// read.
  void WaitForFinished();
  /// Tiles queued or being read.
  std::size_t pending() const;
  /// The counters so far.
  LoaderStats stats() const;

 private:
  void Work();
  LoadedTile Load(const TileKey& key) const;

  const TileSource& source_;
  mutable std::mutex mutex_;
  std::condition_variable work_ready_, tile_finished_;
  std::deque<TileKey> queue_;
  std::unordered_set<std::uint64_t> busy_;  // being read, or finished and not taken
  std::vector<LoadedTile> finished_;
  std::size_t reading_ = 0;
  LoaderStats stats_;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace planet::view
