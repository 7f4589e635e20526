// libplanet: tile stores, the formats a pyramid is kept in (docs/formats.md).
//
// A pyramid is a set of tiles (tile.h) of one TileFormat, described by a
// PyramidManifest, kept either as a directory tree (one file per tile plus
// manifest.json) or as a single-file SQLite archive (a table of tiles keyed
// by the 64-bit tile id, a table of metadata). This place knows how tile
// bytes are encoded and decoded and how they are stored and found; it knows
// nothing of rasters or resampling (pyramid.h makes the tiles).
//
// Readers open either format behind one interface, TileStore. A store is
// one *generation* of the pyramid at its path: the tree or file that was
// there when it was opened, read consistently until the store is closed,
// whatever is published at the path meanwhile (Superseded() says when a
// newer one is there). Every tile is checked against the pyramid's index
// (its size and CRC-32) as it is read; a directory's files are read beneath
// its open descriptor without following any symbolic link.
//
// Writers (TileWriter) write into a staging location so that an interrupted
// build never leaves a tile that looks complete but is not, and can be
// resumed: a directory writer writes each tile file atomically (temporary
// file, then rename); the archive writer commits tiles in SQLite
// transactions and packs them, sorted by id, into the final file at the end
// (so that the file's bytes do not depend on the order tiles were produced
// in). Finishing publishes the result atomically (docs/formats.md,
// "Publication"): readers see the old pyramid or the new one, never a mix.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "planet/error.h"
#include "planet/tile.h"
#include "planet/tile_codec.h"

namespace planet {

/// The version of docs/formats.md that this library writes (and reads).
/// Version 3 adds every tile's size and CRC-32 to the pyramid's index.
inline constexpr int kPyramidFormatVersion = 3;
/// The oldest version it reads: version 1 pyramids are version 2 pyramids
/// whose imagery tiles are all RGBA PNGs; versions 1 and 2 carry no
/// checksums.
inline constexpr int kOldestPyramidFormatVersion = 1;

/// Why a tile that the pyramid's index lists could not be read
/// (TileStore::Read): the store is damaged or changing, not the request.
class TileReadError : public InputError {
 public:
  enum class Kind {
    kUnavailable,  ///< its file is missing or an I/O error occurred: may pass (retry)
    kRefused,      ///< a symbolic link, not a regular file, or larger than MaxTileBytes
    kCorrupt,      ///< its size or CRC-32 differs from the index's: the bytes are wrong
  };
  TileReadError(Kind kind, const std::string& message) : InputError(message), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

/// Tiles at one level, for the manifest.
struct LevelInfo {
  int level = 0;           ///< 0..TileKey::kMaxLevel
  std::uint64_t tiles = 0;  ///< tiles stored at this level
};

/// One input of a pyramid built from many (docs/formats.md, "inputs").
struct ManifestInput {
  std::string path;           ///< as given to the build (what `add` reopens)
  std::uint64_t size = 0;     ///< bytes
  std::string crc32;          ///< zlib CRC-32 of its bytes, 8 hex digits
  int order = 0;              ///< 1-based position in the order the inputs were applied
  std::string vertical = "unspecified";  ///< its vertical datum (vertical.h)
  /// Its lat/lon extent in degrees (east may exceed 180), and whether it
  /// covers the whole body.
  double west = -180, south = -90, east = 180, north = 90;
  bool global = true;
};

/// Everything a reader needs to know about a pyramid (docs/formats.md,
/// "Manifest"). Written as JSON by ToJson with a fixed key order and no
/// timestamps, so that equal pyramids have equal manifests.
struct PyramidManifest {
  int format_version = kPyramidFormatVersion;  ///< docs/formats.md version
  std::string body = "wgs84";        ///< Body::ToString(), re-readable by Body::Parse
  std::string mapping = kDefaultMappingName;  ///< MappingMethodInfo::name
  std::optional<double> mapping_param;  ///< the method's parameter c, if it has one
  TileFormat format;                 ///< layout, data type and encoding of every tile
  int min_level = 0, max_level = 0;  ///< levels present: min_level..max_level
  std::string kind = "elevation";    ///< "elevation" or "imagery"
  bool srgb = false;                 ///< imagery colour codes are sRGB-encoded
  /// Elevation: smallest and largest valid value over all tiles (NaN, NaN if
  /// none); imagery: unused.
  double value_min = 0, value_max = 0;
  /// The input's lat/lon extent in degrees, and whether it covers the whole
  /// body (then every tile of every level is present).
  double west = -180, south = -90, east = 180, north = 90;
  bool global = true;
  std::vector<LevelInfo> levels;     ///< min_level..max_level, in order
  std::string input_name;            ///< the input file's name (no directory)
  std::uint64_t input_size = 0;      ///< bytes
  std::string input_crc32;           ///< zlib CRC-32 of the input's bytes, 8 hex digits
  /// The build's options, as JSON text (an object): what --resume compares.
  std::string build_options = "{}";
  /// Every input in the order applied (builds through RasterMosaic; empty
  /// for a pyramid with only `input`, as written before there were mosaics).
  std::vector<ManifestInput> inputs;
  /// The vertical datum of the heights (elevation built through
  /// RasterMosaic): "unspecified", "ellipsoid" or "geoid".
  std::string vertical = "unspecified";
  /// The geoid grid conversions used: path as given, size and CRC-32 (empty
  /// path: none).
  std::string geoid_path;
  std::uint64_t geoid_size = 0;
  std::string geoid_crc32;

  /// The body and mapping named here. Throws InputError if they are invalid.
  Body GetBody() const;
  Mapping GetMapping() const;
  /// Total tiles over all levels.
  std::uint64_t total_tiles() const;

  /// The manifest as JSON text (2-space indent, fixed key order, trailing
  /// newline).
  std::string ToJson() const;
  /// Parses manifest JSON. Throws InputError naming `what` and the problem
  /// (malformed JSON, a missing or invalid field, an unsupported version).
  static PyramidManifest FromJson(std::string_view json, const std::string& what);
};

/// The two ways a pyramid is kept.
enum class StoreFormat : std::uint8_t {
  kDirectory,  ///< a directory tree (docs/formats.md, "Directory")
  kArchive,    ///< one SQLite file (docs/formats.md, "Archive")
};

/// "directory", "archive".
const char* StoreFormatName(StoreFormat format);

/// The path of a tile inside a directory pyramid, relative to its root:
/// "tiles/F/L/X/Y.EXT".
std::string DirectoryTilePath(const TileKey& tile, const TileFormat& format);

/// A tile's bytes as stored, and their CRC-32 (zlib's polynomial).
struct StoredBytes {
  std::vector<std::uint8_t> bytes;
  std::uint32_t crc32 = 0;
};

/// Reads one generation of a pyramid in either format. Thread-safe: many
/// threads may read.
class TileStore {
 public:
  /// Opens the pyramid at `path`: a directory holding manifest.json, or a
  /// SQLite archive file. Throws InputError naming the path (missing, not a
  /// pyramid, unreadable or invalid manifest or index, unsupported version).
  static std::unique_ptr<TileStore> Open(const std::string& path);
  virtual ~TileStore() = default;

  /// The pyramid's manifest.
  const PyramidManifest& manifest() const { return manifest_; }
  /// The path it was opened from, as given.
  const std::string& path() const { return path_; }
  /// This generation's name: the CRC-32 of the manifest as stored (8 lower
  /// case hex digits). It depends on the pyramid's content only (the same
  /// input and options give the same generation in any release), and two
  /// generations of one path differ in it unless their tiles are the same.
  const std::string& generation() const { return generation_; }
  /// Whether `path()` now holds another generation than this store reads
  /// (a build, `add` or `merge` published a new one). False while the path
  /// is missing (there is nothing newer to open). Cheap: one stat().
  bool Superseded() const;
  /// Which format this store is.
  virtual StoreFormat format() const = 0;
  /// The bytes of `tile` as stored, checked against the index (size and
  /// CRC-32, format version 3); nullopt when the pyramid has no such tile
  /// (its index does not list it, or a level it lacks). Throws
  /// TileReadError when a listed tile cannot be read or is corrupt, and
  /// InputError when the store itself cannot be read.
  virtual std::optional<StoredBytes> Read(const TileKey& tile) const = 0;
  /// Read's bytes alone.
  std::optional<std::vector<std::uint8_t>> ReadBytes(const TileKey& tile) const;
  /// The ids of every stored tile of `level`, ascending.
  virtual std::vector<std::uint64_t> TileIds(int level) const = 0;
  /// The recorded value range of an elevation tile; nullopt when the tile
  /// is absent or the pyramid holds imagery.
  virtual std::optional<TileValueRange> ValueRange(const TileKey& tile) const = 0;

  /// ReadBytes, decoded; nullopt when absent. Throws InputError for bytes
  /// that do not decode.
  std::optional<TileImage> ReadTile(const TileKey& tile) const;

 protected:
  /// A store of `manifest`, named `generation`, read from `path`, whose
  /// file (st_dev, st_ino) was `identity` when opened (Superseded compares
  /// with it; {0, 0}: never superseded).
  TileStore(PyramidManifest manifest, std::string path = "", std::string generation = "",
            std::pair<std::uint64_t, std::uint64_t> identity = {0, 0})
      : manifest_(std::move(manifest)),
        path_(std::move(path)),
        generation_(std::move(generation)),
        identity_(identity) {}

 private:
  PyramidManifest manifest_;
  std::string path_;
  std::string generation_;
  std::pair<std::uint64_t, std::uint64_t> identity_;
};

/// Removes the retired generations beside the pyramid at `path`
/// ("PATH.retired-*", left by publications: docs/formats.md, "Publication")
/// that no reader holds open and whose grace period (10 s) has passed.
/// Publishing sweeps them too; a long-running reader that lets go of an old
/// generation calls this. Never throws; returns how many it removed.
int RemoveRetiredGenerations(const std::string& path);

/// Writes a pyramid's tiles into a staging location and finishes it into
/// its final place. Put is thread-safe.
class TileWriter {
 public:
  /// A writer of `store` format for `format`'s tiles, staging in the
  /// directory `staging` (created if missing; with `resume`, tiles already
  /// complete there are kept and reported by Has, leftovers of interrupted
  /// writes are removed). Without `resume` an archive writer starts empty,
  /// while a directory writer still reports the tile files it finds and
  /// leaves every other file alone: the partitions of a build share one
  /// staging directory, and none may remove another's temporary files.
  /// Throws std::runtime_error naming the path.
  static std::unique_ptr<TileWriter> Create(StoreFormat store, const TileFormat& format,
                                            const std::string& staging, bool resume);
  virtual ~TileWriter() = default;

  /// Whether `tile` is already stored completely in the staging location.
  virtual bool Has(const TileKey& tile) const = 0;
  /// The bytes of a tile for which Has is true; nullopt otherwise. Throws
  /// std::runtime_error when the staging location cannot be read.
  virtual std::optional<std::vector<std::uint8_t>> ReadStaged(const TileKey& tile) const = 0;
  /// Stores one tile. A tile becomes visible to Has (and to a later resume)
  /// only once it is wholly stored. Throws std::runtime_error.
  virtual void Put(const TileKey& tile, const EncodedTile& encoded) = 0;
  /// Stores `tile` as `source` holds it, with `range` (a tile an `add` keeps):
  /// read and checked through source.Read, then hard-linked where both are
  /// directories on one file system, else written. Throws TileReadError or
  /// InputError for an unreadable source tile (or its absence), and
  /// std::runtime_error for a failed write.
  virtual void PutFrom(const TileKey& tile, const TileStore& source,
                       const TileValueRange& range) = 0;
  /// Makes every tile Put so far durable (for a resume) before returning.
  virtual void Flush() = 0;
  /// Takes over the complete tiles that another writer of the same store
  /// format and TileFormat staged in the directory `other_staging` (a
  /// partition's): a directory writer moves their files into its own tree,
  /// an archive writer copies their rows (replacing tiles it has). Has,
  /// ReadStaged and Finish then see them. Leftovers of interrupted writes
  /// there are ignored; a directory that holds no staged tiles adds none.
  /// Throws std::runtime_error.
  virtual void Import(const std::string& other_staging) = 0;
  /// Writes the index and the manifest, publishes the finished pyramid at
  /// `final_path` atomically (replacing what is there: docs/formats.md,
  /// "Publication") and removes the staging location. `ranges` gives every
  /// tile's value range (elevation), in any order. Throws
  /// std::runtime_error.
  virtual void Finish(const PyramidManifest& manifest,
                      const std::vector<std::pair<TileKey, TileValueRange>>& ranges,
                      const std::string& final_path) = 0;
};

}  // namespace planet
