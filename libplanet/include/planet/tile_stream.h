// libplanet: streaming a pyramid's decoded tiles to an engine.
//
// A TileStreamer reads tiles from a TileSource (a pyramid on disk or served
// over HTTP: tile_source.h) on its own threads and keeps the decoded tiles in
// one cache with one byte budget. A renderer asks each frame for the tiles it
// wants, most wanted first, and takes the ones that are ready:
//
//   auto streamer = planet::TileStreamer(planet::OpenTileSource("pyr"), {});
//   planet::TileRequest r = streamer.Request(key, /*priority=*/distance_rank);
//   ...                                   // next frame
//   if (auto tile = r.tile()) Upload(*tile);  // ready (present or absent)
//   r.Cancel();                            // no longer wanted
//
// What it guarantees:
// - Requests run in priority order (higher first; equal priorities in the
//   order they came) on `threads` workers; a request never blocks its caller
//   (Get and Pin are the blocking forms).
// - One fetch per tile: requests for a tile that is queued or being read
//   join that fetch, from any number of threads; its priority is the highest
//   of the requests still wanting it.
// - Cancel() drops a request; a queued fetch that no request wants any more
//   is never read. A fetch already being read finishes and is cached.
// - The cache's bytes (decoded pixels plus kEntryOverhead per tile, absent
//   tiles included) stay within the budget after every insertion: least
//   recently used tiles go first; pinned tiles (Pin) never go, so the total
//   passes the budget only while the pins alone hold more.
// - Faults are never cached: a tile that cannot be read fails its requests
//   (status kFailed, with the source's message) and a later request reads it
//   again.
// - Generations: every tile comes from the generation that is current when
//   it is read, and carries it. Refresh() (or the watcher thread, with
//   refresh_interval_s) switches to a newly published generation: cached
//   tiles of the old one are no longer answered, and a fetch that was being
//   read from it is read again from the new one, so every request that ends
//   after a switch ends with a tile of the new generation. A reader that
//   keeps tiles across frames (a renderer's GPU copies) drops them when
//   generation() changes, so that it never draws two generations at once.
//   SampleMany and Profile read every place from one generation.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/sample.h"
#include "planet/store.h"
#include "planet/tile.h"
#include "planet/tile_source.h"

namespace planet {

/// A tile as the streamer hands it out: immutable, shared.
struct StreamedTile {
  TileKey key;
  /// The generation it was read from (its manifest, its version).
  std::shared_ptr<const PyramidGeneration> generation;
  bool present = false;  ///< false: the pyramid has no such tile (image empty)
  TileImage image;       ///< the decoded pixels (DecodeTile)
  /// Elevation: the smallest and largest valid value of the decoded pixels,
  /// border included (NaN, NaN when none is valid); imagery: NaN, NaN.
  TileValueRange range;
  std::size_t stored_bytes = 0;  ///< size of the stored bytes it was decoded from
};

/// Where a request stands.
enum class TileRequestStatus : std::uint8_t {
  kPending,    ///< queued or being read
  kDone,       ///< tile() holds the tile (present or absent)
  kFailed,     ///< it could not be read or decoded: error() says why
  kCancelled,  ///< Cancel() was called first
};

class TileStreamer;

/// A handle to one request. Copies share the request. Thread-safe; valid
/// after the streamer is gone (pending requests then end kCancelled).
class TileRequest {
 public:
  TileRequest() = default;  ///< no request: status kCancelled, tile null
  /// Where the request stands now.
  TileRequestStatus status() const;
  bool done() const { return status() != TileRequestStatus::kPending; }
  /// The tile once kDone, else null. Never blocks.
  std::shared_ptr<const StreamedTile> tile() const;
  /// Blocks until the request is no longer pending; then tile().
  std::shared_ptr<const StreamedTile> Wait() const;
  /// Why it failed ("" unless kFailed).
  std::string error() const;
  /// The key requested.
  TileKey key() const;
  /// Drops the request (nothing when it is no longer pending).
  void Cancel();
  /// Makes the request's priority `priority` (higher is sooner).
  void SetPriority(double priority);

  struct State;  // implementation

 private:
  friend class TileStreamer;
  explicit TileRequest(std::shared_ptr<State> state) : state_(std::move(state)) {}
  std::shared_ptr<State> state_;
};

/// Keeps one tile in the streamer's cache while it lives (TileStreamer::Pin).
/// Movable; destroying or Release()ing it lets the tile be evicted again.
class TilePin {
 public:
  TilePin() = default;
  TilePin(TilePin&& other) noexcept;
  TilePin& operator=(TilePin&& other) noexcept;
  ~TilePin();
  /// The pinned tile (null for an empty pin).
  const std::shared_ptr<const StreamedTile>& tile() const { return tile_; }
  /// Whether the cache holds it pinned (false when it is larger than the
  /// whole budget: then only this pin's reference keeps it).
  bool pinned() const { return pinned_; }
  void Release();

 private:
  friend class TileStreamer;
  std::shared_ptr<void> core_;  // the streamer's state, kept alive
  void (*unpin_)(void*, std::uint64_t) = nullptr;
  std::shared_ptr<const StreamedTile> tile_;
  bool pinned_ = false;
};

/// How a streamer works.
struct TileStreamerOptions {
  /// The cache's byte budget: decoded pixels plus kEntryOverhead per tile.
  std::size_t byte_budget = std::size_t{256} << 20;
  /// Worker threads reading and decoding, >= 1.
  int threads = 2;
  /// > 0: a watcher thread calls Refresh() this often (seconds); 0: only the
  /// caller does.
  double refresh_interval_s = 0;
};

/// Counters of a streamer since it was made, and its state now. Every
/// Request() (Get and Pin make one) counts once, in exactly one of hits,
/// joined and fetches.
struct TileStreamerStats {
  std::uint64_t requests = 0;
  std::uint64_t hits = 0;     ///< answered from the cache at once
  std::uint64_t joined = 0;   ///< joined a fetch queued or being read
  std::uint64_t fetches = 0;  ///< started a fetch of their own
  std::uint64_t lookups = 0, lookup_hits = 0;  ///< Find() calls, and those it answered
  std::uint64_t loaded = 0;     ///< fetches read and decoded (present tiles)
  std::uint64_t absent = 0;     ///< fetches that found no tile
  std::uint64_t failed = 0;     ///< fetches that could not be read or decoded
  std::uint64_t cancelled = 0;  ///< fetches dropped before they were read
  std::uint64_t reread = 0;     ///< fetches read again after a generation switch
  std::uint64_t bytes_read = 0;  ///< stored bytes read from the source
  double read_seconds = 0;       ///< worker thread-seconds spent reading and decoding
  std::uint64_t evictions = 0;
  std::uint64_t generation_switches = 0;
  std::size_t entries = 0, bytes = 0;  ///< cached now, and the bytes charged
  std::size_t pinned_entries = 0, pinned_bytes = 0;
  std::size_t budget = 0;
  std::size_t queued = 0, reading = 0;  ///< fetches waiting, and being read now
};

/// Streams one source's tiles. Thread-safe: every method may be called from
/// any number of threads.
class TileStreamer {
 public:
  /// Per-tile bookkeeping charged on top of the decoded pixels, bytes.
  static constexpr std::size_t kEntryOverhead = 256;
  /// The priority of Get and Pin: before every Request.
  static constexpr double kUrgent = std::numeric_limits<double>::infinity();

  /// Streams `source` (not null). Throws std::invalid_argument for a null
  /// source, threads < 1 or a negative or non-finite refresh interval, and
  /// InputError when the source's manifest has an invalid body or mapping.
  TileStreamer(std::shared_ptr<TileSource> source, const TileStreamerOptions& options = {});
  /// Cancels the queued fetches and waits for the ones being read.
  ~TileStreamer();
  TileStreamer(const TileStreamer&) = delete;
  TileStreamer& operator=(const TileStreamer&) = delete;

  const TileSource& source() const;
  /// The generation whose tiles are answered now.
  std::shared_ptr<const PyramidGeneration> generation() const;
  /// Its body and mapping (the pyramid's: an engine cannot pick others).
  Body body() const;
  Mapping mapping() const;

  /// The cached tile `key` of the current generation, or null. Never blocks
  /// on a read, never starts one.
  std::shared_ptr<const StreamedTile> Find(const TileKey& key) const;
  /// Asks for `key` with `priority` (higher first): done at once when cached,
  /// else joined to the tile's fetch or queued.
  TileRequest Request(const TileKey& key, double priority = 0);
  /// Request(key, kUrgent).Wait(): the tile (present or absent). Throws
  /// InputError (TileReadError for a store fault) with the source's message
  /// when it cannot be read or decoded.
  std::shared_ptr<const StreamedTile> Get(const TileKey& key);
  /// Get(key), kept in the cache while the returned pin lives.
  TilePin Pin(const TileKey& key);

  /// Asks the source for a newer generation and switches to it (true).
  /// Throws InputError when the source cannot be asked (nothing changes).
  bool Refresh();
  /// Why the watcher's last Refresh failed ("" when it did not).
  std::string refresh_error() const;

  /// The pyramid's value at geodetic (lat, lon) degrees at `level` (unset:
  /// the deepest), as TileCache::Sample computes it; reads the tile when it
  /// is not cached (blocking). Throws std::invalid_argument for a bad place
  /// or level, InputError when the tile cannot be read.
  PyramidSample Sample(double lat, double lon, std::optional<int> level = std::nullopt);
  /// Sample at every place into `out` (same size), all from one generation,
  /// without allocating per place. Checks every place first.
  void SampleMany(std::span<const LatLon> places, std::span<PyramidSample> out,
                  std::optional<int> level = std::nullopt);

  TileStreamerStats stats() const;

  struct Core;  // implementation

 private:
  std::shared_ptr<Core> core_;
};

}  // namespace planet
