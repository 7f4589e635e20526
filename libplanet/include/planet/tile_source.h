// libplanet: where a reader's tiles come from, one generation at a time.
//
// A TileSource is one pyramid as an engine reads it: on disk (a directory or
// SQLite archive, through TileStore) or served by `planet-tile serve` over
// HTTP (docs/server.md). Both give the same manifest and the same stored
// bytes, so a tile decodes (DecodeTile) to the same pixels from either.
//
// A pyramid's path can be republished while it is read (a build, `add` or
// `merge`: docs/formats.md, "Publication"); each publication is a new
// *generation*, named by its version (TileStore::generation(): 8 hex digits
// of the manifest's CRC-32). A PyramidGeneration reads one generation only,
// however long it is held and whatever is published meanwhile; the source's
// current() is the newest one it has seen, and Refresh() looks for a newer
// one. A reader that must not mix two generations (a frame of a renderer, a
// profile) takes one PyramidGeneration and reads all its tiles from it;
// TileStreamer (tile_stream.h) does that for its callers.
//
//   std::shared_ptr<planet::TileSource> source = planet::OpenTileSource("pyr");
//   auto generation = source->current();
//   std::optional<planet::StoredBytes> bytes = generation->Read(planet::TileKey(2, 5, 10, 12));
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "planet/store.h"
#include "planet/tile.h"

namespace planet {

/// One generation of a pyramid: its manifest and its tiles' stored bytes.
/// Immutable and thread-safe: any number of threads may Read at once.
class PyramidGeneration {
 public:
  virtual ~PyramidGeneration() = default;
  /// The generation's manifest (body, mapping, tile format, levels, kind).
  const PyramidManifest& manifest() const { return manifest_; }
  /// Its version: TileStore::generation() of the pyramid that was published
  /// (8 lower-case hex digits; "" for a store that has none).
  const std::string& version() const { return version_; }
  /// The stored bytes of `tile` in this generation and their CRC-32;
  /// nullopt when the pyramid has no such tile (outside its coverage, a
  /// level it lacks). Throws TileReadError when a tile it lists cannot be
  /// read or is corrupt (kUnavailable: a transient fault, such as a server
  /// that cannot be reached or no longer serves this generation, which may
  /// pass on retry), InputError when the source itself fails.
  virtual std::optional<StoredBytes> Read(const TileKey& tile) const = 0;

 protected:
  PyramidGeneration(PyramidManifest manifest, std::string version)
      : manifest_(std::move(manifest)), version_(std::move(version)) {}

 private:
  PyramidManifest manifest_;
  std::string version_;
};

/// One pyramid, followed across its generations. Thread-safe.
class TileSource {
 public:
  virtual ~TileSource() = default;
  /// Where the tiles come from, for messages: the path or the URL.
  virtual const std::string& name() const = 0;
  /// The newest generation seen (when opened, or by the last Refresh that
  /// switched). Never null; held generations stay readable.
  virtual std::shared_ptr<const PyramidGeneration> current() const = 0;
  /// Looks whether a newer generation has been published (a store: its path
  /// now holds another tree or file, one stat(); HTTP: /metadata names
  /// another version) and, if so, opens it, makes it current and returns
  /// true. Throws InputError naming the source when the new generation
  /// cannot be opened or the server cannot be asked; current() is then
  /// unchanged.
  virtual bool Refresh() = 0;
};

/// The pyramid at `path` (a directory holding manifest.json or a SQLite
/// archive: TileStore::Open). Throws InputError naming the path.
std::shared_ptr<TileSource> OpenStoreSource(const std::string& path);

/// Limits of an HTTP source.
struct HttpSourceOptions {
  double connect_timeout_s = 5;   ///< to open a connection, seconds
  double request_timeout_s = 30;  ///< to send a request and read its answer, seconds
  int max_idle_connections = 8;   ///< keep-alive connections kept for reuse
};

/// The pyramid that `planet-tile serve` serves at `url` (http://host[:port]
/// with an optional path prefix; no https). Opening reads GET {url}/metadata:
/// its "manifest" object, its "version" and its "tiles" URL template (a
/// string or TileJSON's list; absolute or under the server), whose {face},
/// {level}, {x} and {y} are filled in per tile. Every tile is read with
/// ?v=<version> (the generation's bytes, immutable: docs/server.md), so a
/// generation keeps reading its own bytes while the server keeps it (60 s
/// after a publication by default); after that its reads throw
/// TileReadError kUnavailable. 200 gives the bytes (their CRC-32 computed
/// here), 404 for a tile outside the coverage gives nullopt, anything else
/// TileReadError. Throws InputError naming the URL when the server cannot
/// be reached ("URL: cannot reach the server (...)") or /metadata is not a
/// planet-tile metadata object.
std::shared_ptr<TileSource> OpenHttpSource(const std::string& url,
                                           const HttpSourceOptions& options = {});

/// OpenHttpSource for text that starts with "http://", else OpenStoreSource.
std::shared_ptr<TileSource> OpenTileSource(const std::string& path_or_url);

/// `url_template` with {face}, {level}, {x} and {y} replaced by the key's
/// decimal numbers (other text kept as it is).
std::string ExpandTileUrlTemplate(const std::string& url_template, const TileKey& tile);

}  // namespace planet
