// libplanet: the tile codec. What a stored tile holds (TileFormat: layout,
// sample type, encoding), and the encoders and decoder between its samples
// and its bytes (docs/formats.md, "Tile data types and encodings"). Used by the stores
// (store.h), the build and every reader; implemented in tile_codec.cc.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "planet/tile.h"

namespace planet {

/// What one stored sample is.
enum class TileDataType : std::uint8_t {
  kRgba8,    ///< imagery: 4 channels of 8 bits, colour sRGB (or linear) codes, alpha 0 = no data
  kFloat32,  ///< elevation: one float32 channel in the data's units, NaN = no data
  kInt16,    ///< elevation: one int16 channel, value = code * scale + offset, -32768 = no data
};

/// How a tile's samples are turned into bytes.
enum class TileEncoding : std::uint8_t {
  kPng,      ///< PNG: RGBA 8-bit (kRgba8) or grey 16-bit (kInt16, code + 32768)
  kRaw,      ///< float32 little-endian samples, rows top to bottom, no header
  kDeflate,  ///< kRaw's bytes compressed as one zlib (RFC 1950) stream
  /// kRaw's bytes split into four byte planes (all samples' byte 0, then
  /// byte 1, 2, 3), compressed as one Zstandard (RFC 8878) frame: ten times
  /// faster than deflate and smaller, the float32 default.
  kZstd,
};

/// "rgba8", "float32", "int16".
const char* TileDataTypeName(TileDataType type);
/// The type called `name`, if any.
std::optional<TileDataType> ParseTileDataType(std::string_view name);
/// "png", "raw", "deflate", "zstd".
const char* TileEncodingName(TileEncoding encoding);
/// The encoding called `name`, if any.
std::optional<TileEncoding> ParseTileEncoding(std::string_view name);

/// The layout and sample format of every tile of a pyramid.
struct TileFormat {
  TileLayout layout;                          ///< N interior pixels, B border pixels
  TileDataType type = TileDataType::kFloat32;
  TileEncoding encoding = TileEncoding::kZstd;
  double scale = 1, offset = 0;               ///< kInt16 only: value = code * scale + offset

  /// Stored pixels per side, N + 2B.
  int stored_size() const { return layout.tile_size + 2 * layout.border; }
  /// Channels per stored pixel: 4 for kRgba8, else 1.
  int channels() const { return type == TileDataType::kRgba8 ? 4 : 1; }
  /// Samples of one decoded tile, stored_size()^2 * channels().
  std::size_t sample_count() const {
    return static_cast<std::size_t>(stored_size()) * stored_size() * channels();
  }
  /// Whether `encoding` can hold `type` (png: rgba8, int16; raw, deflate,
  /// zstd: float32).
  bool valid() const;
  /// The file name extension of a tile in a directory pyramid: "png",
  /// "f32", "f32z" (deflate), "f32s" (zstd).
  const char* extension() const;
};

/// The largest stored tile readers accept, bytes: twice the decoded size
/// (stored_size^2 * channels * 4) plus 1 MiB, far above what any encoding
/// writes. A larger file is refused before it is read.
std::uint64_t MaxTileBytes(const TileFormat& format);

/// The smallest and largest valid value of an elevation tile (all its stored
/// pixels, border included, as stored: after int16 quantisation), the data's
/// units; NaN, NaN for a tile with no valid pixel.
struct TileValueRange {
  float min = 0, max = 0;
};

/// One tile's encoded bytes and value range.
struct EncodedTile {
  std::vector<std::uint8_t> bytes;  ///< the tile as stored (docs/formats.md)
  TileValueRange range;  ///< elevation only; NaN for imagery
};

/// Encodes an elevation tile: `values` holds format.sample_count() floats
/// (stored_size^2, rows top to bottom, NaN = no data). int16 rounds
/// (value - offset) / scale to the nearest code, clamped to [-32767, 32767].
/// Deterministic: the same values give the same bytes. Throws
/// std::invalid_argument for a wrong size or an imagery format.
EncodedTile EncodeElevationTile(const TileFormat& format, std::span<const float> values);

/// Encodes an imagery tile from RGBA8 pixels (stored_size^2 * 4 bytes).
/// Throws std::invalid_argument for a wrong size or a non-imagery format.
EncodedTile EncodeImageryTile(const TileFormat& format, std::span<const std::uint8_t> rgba);

/// Rounds elevation values in place to what a tile of `format` stores and
/// decodes them to: for int16, DecodeTile(EncodeElevationTile(v)) sample by
/// sample (NaN stays NaN); float32 values are stored exactly and left as they
/// are. Builds round every interior so before it feeds coarser levels, so
/// that a tile read back (planet-tile add, --resume) gives the very values
/// the build used. Throws std::invalid_argument for an imagery format.
void RoundToStoredValues(const TileFormat& format, std::span<float> values);

/// The value range EncodeElevationTile would record, without encoding.
TileValueRange ElevationTileRange(const TileFormat& format, std::span<const float> values);

/// A decoded tile: format.sample_count() floats, channel-interleaved, rows
/// top to bottom. Elevation in its units (NaN = no data); imagery as the 8-bit
/// codes 0..255 (exact), alpha last.
struct TileImage {
  int size = 0;      ///< stored pixels per side
  int channels = 0;  ///< 1 or 4
  std::vector<float> values;
  /// Channel `c` of stored pixel (i, j).
  float at(int i, int j, int c = 0) const {
    return values[(static_cast<std::size_t>(j) * size + i) * channels + c];
  }
};

/// Decodes tile bytes of `format`. Throws InputError (error.h) naming
/// `what` when the bytes are not a valid tile of that format.
TileImage DecodeTile(const TileFormat& format, std::span<const std::uint8_t> bytes,
                     const std::string& what);

}  // namespace planet
