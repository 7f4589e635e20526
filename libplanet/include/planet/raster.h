// libplanet: equirectangular raster input.
//
// A RasterSource is one input raster: what it is (RasterSpec: size, channels,
// sample type, nodata, scale/offset, and where its pixels lie on the body,
// GeoReference) and its pixels, read through OpenImageIO in blocks that a
// byte-bounded LRU cache keeps, so that inputs larger than memory work.
// GeoTIFF georeferencing is read with libgeotiff/libtiff; images without it
// (JPEG, PNG, plain TIFF) take an Extent from the caller.
//
// Pixel coordinates follow the pixel-is-area convention of coords.h: pixel
// (i, j) covers [i, i + 1) x [j, j + 1), its centre is (i + 0.5, j + 0.5),
// column 0 is the west edge and row 0 the north edge.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "planet/error.h"

namespace planet {

/// The sample types libplanet reads.
enum class SampleType : std::uint8_t { kUInt8, kUInt16, kInt16, kFloat32, kFloat64 };

/// Lower-case name of a sample type ("uint8", ..., "float64").
const char* SampleTypeName(SampleType type);

/// A lat/lon rectangle in degrees: west, south, east, north. east may exceed
/// 180 (or be less than west + 360 after wrapping) for rectangles that cross
/// the antimeridian; a global extent is (-180, -90, 180, 90).
struct Extent {
  double west = -180, south = -90, east = 180, north = 90;
  /// Parses "W,S,E,N" (degrees). Throws std::invalid_argument naming the
  /// problem (not four numbers, south >= north, latitudes outside [-90, 90],
  /// east <= west, a width over 360 degrees).
  static Extent Parse(const std::string& text);
};

/// Where a raster's pixels lie: a regular latitude/longitude grid, always in
/// the pixel-is-area convention (a PixelIsPoint file is converted on open).
struct GeoReference {
  double west = -180;      ///< longitude of the west edge of column 0, degrees
  double north = 90;       ///< latitude of the north edge of row 0, degrees
  double lon_step = 1;     ///< degrees of longitude per column, > 0
  double lat_step = 1;     ///< degrees of latitude per row (rows run south), > 0
  bool pixel_is_point = false;  ///< the file declared PixelIsPoint (informational)
  std::string crs;         ///< e.g. "EPSG:4326", "user-defined geographic", "RasterOpenOptions::extent"
  /// Semi-axes (metres) of the CRS's ellipsoid where the file names one
  /// (0 when unknown); the body of the build defines the geometry, this is
  /// only compared with it to warn.
  double crs_semi_major = 0, crs_semi_minor = 0;

  /// Columns in 360 degrees of longitude when that is a whole number of
  /// columns no larger than the raster (a global raster: longitudes wrap);
  /// 0 otherwise.
  int PeriodColumns(int width) const;
};

/// What a raster is.
struct RasterSpec {
  std::string path;
  int width = 0, height = 0;
  int channels = 0;            ///< 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA
  SampleType type = SampleType::kUInt8;
  GeoReference geo;
  std::optional<double> nodata;  ///< raw sample value meaning "no data" (GDAL_NODATA)
  double scale = 1, offset = 0;  ///< value = raw * scale + offset (GDAL metadata)
  bool tiled = false;
  int tile_width = 0, tile_height = 0;  ///< for tiled files
  std::string format;             ///< OpenImageIO's format name ("tiff", "jpeg", ...)

  /// Whether this is 8-bit imagery (see RasterOpenOptions::imagery): blocks
  /// hold its channels normalised to [0, 1], colour premultiplied by alpha.
  bool imagery = false;
  /// Whether imagery colour is sRGB decoded to linear light in blocks.
  bool srgb = false;

  /// Whether the last channel is alpha (2 or 4 channels).
  bool has_alpha() const { return channels == 2 || channels == 4; }
};

/// The most bytes of a mapped (read in place) input the block cache keeps
/// mapped: 64 MiB. Such a block is a view of the file's pages, which stay
/// in the page cache when the block is dropped, so bringing one back costs
/// a few minor page faults and no decoding: a larger budget saves nothing
/// and keeps the pages in the process's resident memory (measured:
/// `planet-tile faces` of an 8192 x 4096 RGB TIFF ran faster and 30 MB
/// smaller with this budget than with 512 MiB).
inline constexpr std::size_t kMappedCacheBytes = std::size_t(64) << 20;

/// Options for opening a raster.
struct RasterOpenOptions {
  /// Extent of an image that has no georeferencing (--extent / --global).
  /// For a georeferenced file it must be unset (a mismatch would be silent).
  std::optional<Extent> extent;
  /// Byte budget of the decoded-block cache (--cache-mb). An uncompressed
  /// TIFF read in place (mapped) keeps at most kMappedCacheBytes of it
  /// mapped, whatever this says: see kMappedCacheBytes.
  std::size_t cache_bytes = std::size_t(512) << 20;
  /// Whether the raster is 8-bit imagery rather than elevation (or other
  /// data); unset: yes for uint8 with 3 or 4 channels. Only uint8 can be.
  std::optional<bool> imagery;
  /// Whether imagery colour is sRGB, filtered in linear light (decoded on
  /// read, encoded on write: averaging sRGB codes directly darkens edges and
  /// fine detail). False filters the 8-bit codes as they are.
  bool linear_light = true;
  /// Receives warnings (lossy float64, CRS ellipsoid differs, ...).
  std::function<void(const std::string&)> warn;
};

// One block of a raster's pixels as the cache holds it, and how a pixel is
// turned into values: internal (libplanet/src/raster_block.h), used by the
// resampler's loops.
struct RasterBlock;
struct PixelDecoder;

/// Cache statistics, for tests and benchmarks.
struct RasterCacheStats {
  std::size_t block_reads = 0;   ///< blocks decoded from the file
  std::size_t hits = 0;          ///< block requests served from the cache
  std::size_t bytes_read = 0;    ///< decoded bytes produced
  std::size_t peak_bytes = 0;    ///< largest cache size reached
};

/// Reads the samples of pixels [x0, x0 + width) x [y0, y0 + height) of a
/// raster (see RasterSource::FromReader) into `out`: channel-interleaved
/// samples of the raster's type, row r of the region starting at
/// out + r * row_bytes. Called from many threads at once, for different
/// regions; throws InputError (naming the input) when the pixels cannot
/// be read.
using RegionReader = std::function<void(int x0, int y0, int width, int height,
                                        unsigned char* out, std::size_t row_bytes)>;

/// One input raster. Thread-safe: many threads may call Block() at once.
class RasterSource {
 public:
  /// Opens `path` and reads its spec and georeferencing. Throws InputError
  /// (missing file, not an image, truncated, zero or absurd size,
  /// unsupported sample type or channel count, a projected CRS, a rotated or
  /// sheared transform, no georeferencing without options.extent).
  static std::unique_ptr<RasterSource> Open(const std::string& path,
                                            const RasterOpenOptions& options = {});
  /// A raster whose pixels a function gives (a mosaic's pieces on one
  /// grid read as one raster, pixels in memory, a reader of another
  /// format): `spec` says what it is (size 1..2^30 a side, 1..4 channels,
  /// type uint8, uint16, int16 or float32, positive finite steps; nodata,
  /// scale/offset, imagery and sRGB as for a file: imagery is uint8, or
  /// float32 holding values in [0, 1], colour already in linear light
  /// when `srgb`, alpha not premultiplied), `read` gives its samples block
  /// by block (256 pixels a side) into the block cache of `cache_bytes`.
  /// Throws std::invalid_argument for a spec that breaks those rules.
  static std::unique_ptr<RasterSource> FromReader(RasterSpec spec, RegionReader read,
                                                  std::size_t cache_bytes);
  ~RasterSource();

  const RasterSpec& spec() const { return spec_; }

  /// Side length of the square blocks the cache holds, pixels: a power of
  /// two (256, or the file's tile size where that is a larger one).
  int block_size() const { return block_size_; }

  /// The block holding pixel (x, y) (0 <= x < width, 0 <= y < height),
  /// read on first use. Throws InputError when the file cannot be read.
  std::shared_ptr<const RasterBlock> Block(int x, int y) const;

  /// The values of pixel (x, y) of `block` into out[0..channels): raw * scale
  /// + offset; imagery normalised to [0, 1] (colour in linear light when
  /// sRGB) with colour premultiplied by alpha. Returns false (and NaNs) where
  /// the pixel is no data: its samples equal the nodata value, or a value is
  /// not finite.
  bool Decode(const RasterBlock& block, int x, int y, float* out) const;

  /// The decoder Decode uses, for tight loops (raster_block.h).
  const PixelDecoder& decoder() const { return *decoder_; }

  /// Decode of pixel (x, y) through Block(): for tests and one-off reads.
  std::vector<float> PixelValues(int x, int y) const;

  RasterCacheStats cache_stats() const;

 private:
  RasterSource();
  // The decoding tables and decoder of spec_ (Open and FromReader).
  void InitDecoding();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  RasterSpec spec_;
  std::unique_ptr<PixelDecoder> decoder_;
  int block_size_ = 256;
};

}  // namespace planet
