// planet-view: where a pyramid's tiles come from.
//
// A TileSource hands out one pyramid's manifest and its tiles' stored bytes
// (docs/formats.md), from a local pyramid (a directory or SQLite archive,
// through the library's TileStore) or from `planet-tile serve` over HTTP.
// The renderer decodes the bytes itself (planet::DecodeTile), so both sources
// give exactly the same tiles.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "planet/store.h"
#include "planet/tile.h"

namespace planet::view {

/// One pyramid's tiles, by key. ReadBytes is thread-safe: the loader calls it
/// from several threads at once.
class TileSource {
 public:
  virtual ~TileSource() = default;
  /// The pyramid's manifest (body, mapping, tile format, levels, kind).
  virtual const PyramidManifest& manifest() const = 0;
  /// The stored bytes of `tile`; nullopt when the pyramid has no such tile
  /// (a regional pyramid's tiles outside its extent). Throws InputError
  /// (planet/raster.h) when the source cannot be read.
  virtual std::optional<std::vector<std::uint8_t>> ReadBytes(const TileKey& tile) const = 0;
  /// Where the tiles come from, for messages: the path or the URL.
  virtual std::string name() const = 0;
};

/// A pyramid on disk: a directory holding manifest.json or a SQLite archive
/// (TileStore::Open). Throws InputError naming the path.
std::unique_ptr<TileSource> OpenLocalTileSource(const std::string& path);

/// The pyramid that `planet-tile serve` serves at `url` (http://host:port,
/// optionally with a path prefix; docs/server.md): GET {url}/metadata gives
/// a JSON object whose "manifest" member is the pyramid's manifest and whose
/// "tiles" member is the URL template of its tiles (a string or TileJSON's
/// list of them, absolute or a path under `url`) with {face}, {level}, {x}
/// and {y}; GET on a tile's URL gives its stored bytes, or 404 when it is
/// absent. Throws InputError naming the URL when the server cannot be
/// reached or answers something else.
std::unique_ptr<TileSource> OpenHttpTileSource(const std::string& url);

/// OpenHttpTileSource for text that starts with http://, else
/// OpenLocalTileSource.
std::unique_ptr<TileSource> OpenTileSource(const std::string& path_or_url);

/// The URL path of `tile` under a tile URL template: {face}, {level}, {x} and
/// {y} replaced by the key's numbers (other text kept as it is).
std::string ExpandTileUrlTemplate(const std::string& url_template, const TileKey& tile);

}  // namespace planet::view
