// planet-tile serve: the generations of the served pyramid (docs/server.md,
// "Updates while serving"). A build, `add` or `merge` publishes a new
// generation at the pyramid's path atomically (docs/formats.md,
// "Publication"); the server notices it (Refresh, every 500 ms), opens it
// with a new tile cache and switches every request to it at once. The
// generation before stays open for a while, so that requests naming its
// version (?v=) still get its bytes, never the new generation's.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "planet/store.h"
#include "planet/tile_cache.h"

namespace planet::server {

/// One generation of the served pyramid: its store, its cache and the
/// texts derived from it. Immutable once made.
struct Generation {
  std::shared_ptr<const TileStore> store;
  std::shared_ptr<const TileCache> cache;
  std::string version;        ///< store->generation(): ?v=, ETags, X-Pyramid-Generation
  std::string manifest_json;  ///< the manifest as /metadata shows it
};

/// The current generation of a pyramid and the ones kept before it.
/// Thread-safe.
class ServedPyramid {
 public:
  /// Serves `store` (its path is watched), each generation with a cache of
  /// `cache_bytes`; a superseded generation is kept `keep_seconds`.
  ServedPyramid(std::shared_ptr<const TileStore> store, std::size_t cache_bytes,
                int keep_seconds);

  /// The generation requests use now.
  std::shared_ptr<const Generation> current() const;
  /// The generation named `version`: the current one or one still kept;
  /// null when none is.
  std::shared_ptr<const Generation> Find(std::string_view version) const;

  /// Switches to the generation now at the path when there is a new one
  /// (true), drops kept generations whose time is up and sweeps retired
  /// directories. Never throws: a new generation that cannot be opened is
  /// left (the current one goes on being served) and its error kept.
  bool Refresh();

  /// The versions of the generations kept besides the current one.
  std::vector<std::string> kept_versions() const;
  /// Why the last attempt to open a new generation failed ("" if it did not).
  std::string refresh_error() const;
  /// How many times Refresh switched generations.
  std::uint64_t switches() const;

 private:
  static std::shared_ptr<const Generation> Make(std::shared_ptr<const TileStore> store,
                                                std::size_t cache_bytes);

  std::size_t cache_bytes_;
  std::chrono::seconds keep_;
  mutable std::mutex mutex_;
  std::shared_ptr<const Generation> current_;
  /// Superseded generations and when they were.
  std::vector<std::pair<std::shared_ptr<const Generation>, std::chrono::steady_clock::time_point>>
      old_;
  std::string refresh_error_;
  std::uint64_t switches_ = 0;
};

}  // namespace planet::server
