// libplanet: building and sampling tile pyramids.
//
// A pyramid holds, per cube face, a mipmap quadtree of square tiles
// (tile.h) from level 0 to a maximum level, in one of the formats of
// store.h. The build:
//
//  1. chooses the maximum level (ChooseMaxLevel: the first level whose
//     pixels are at least as fine as the input's) and the tiles to make
//     (every tile for a global input; for a regional one the tiles its
//     extent covers, plus their ancestors);
//  2. at the maximum level resamples each tile's N x N interior (resample.h)
//     and keeps it as float (linear light for imagery), in memory or, past
//     a memory budget, in a temporary file;
//  3. at each coarser level computes interiors from the four children with
//     a 2 x 2 box filter that skips no-data (NaN only where all four are),
//     weighting colour by alpha;
//  4. fills each tile's border by copying the neighbouring tiles' interior
//     samples at the same level (BorderSource), across cube edges too, so
//     that a border is bit-identical to the neighbour's interior;
//  5. encodes each tile (store.h) and writes it through a TileWriter.
//
// Determinism: a tile's bytes depend only on the input and the options, not
// on the thread count or the order of work; tiles already complete in the
// staging location are kept by --resume, and the result is byte-identical to
// an uninterrupted build. (float32 tiles hold their interiors exactly, so a
// resume decodes the deepest level's complete tiles instead of resampling
// them; int16 and rgba8 interiors are resampled again.)
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/raster.h"
#include "planet/resample.h"
#include "planet/store.h"
#include "planet/tile.h"

namespace planet {

/// The interior pixel that border pixel (i, j) of `tile`'s stored image
/// copies: pixel (x, y) in [0, N)^2 of the interior of `source` (a tile at
/// the same level). The border pixel's centre, in the unfolded adjusted
/// coordinates of the tile's face, is folded onto the face that holds it
/// (UnfoldAdjusted); it lands exactly on the centre of that pixel, at the
/// same depth from a cube edge. Past a cube corner UnfoldAdjusted's clamp
/// decides. (i, j) may also be an interior pixel: then source is `tile`.
struct BorderSource {
  TileKey source;   ///< the tile whose interior holds the sample
  int x = 0, y = 0;  ///< interior pixel, [0, N)^2 (stored pixel x + B, y + B)
};
/// See BorderSource. Requires 0 <= i, j < N + 2B.
BorderSource BorderSourcePixel(const TileKey& tile, const TileLayout& layout, int i, int j);

/// The largest angle, radians, that one pixel of a level-`level` tile of
/// `tile_size` interior pixels spans along either image axis, over the
/// whole face, under `mapping` (for the gnomonic mapping it is the face
/// centre's 2 / (N 2^L)).
double MaxPixelAngle(const Mapping& mapping, int tile_size, int level);

/// The level whose pixels are first at least as fine as the input's finest
/// pixels: the smallest L with MaxPixelAngle <= the input's pixel angle
/// (min of its latitude and longitude steps, radians). In [0, 20].
int ChooseMaxLevel(const GeoReference& geo, const Mapping& mapping, int tile_size);

/// The tiles a build makes at `max_level` and every coarser level:
/// tiles[L] sorted by id, for L in 0..max_level. Global inputs give every
/// tile; regional ones the tiles covering the extent and their ancestors.
std::vector<std::vector<TileKey>> PyramidTiles(const Body& body, const Mapping& mapping,
                                               const Extent& extent, bool global, int max_level);

/// Progress of a build: the deepest level's tiles resampled, and tiles
/// finished (written, or found complete by a resume) of all levels.
struct BuildProgress {
  std::uint64_t resampled = 0, to_resample = 0;  ///< deepest level, resampled of all
  std::uint64_t done = 0, total = 0;             ///< finished of all tiles
  std::uint64_t skipped = 0;  ///< of `done`, tiles a resume found complete
  /// Fraction of the whole build's work done, in [0, 1] (resampling a tile
  /// counted as much as finishing one).
  double fraction() const {
    const double all = static_cast<double>(to_resample + total);
    return all > 0 ? static_cast<double>(resampled + done) / all : 1.0;
  }
};

/// Options of BuildPyramid.
struct PyramidBuildOptions {
  std::string output;                        ///< the pyramid's final path
  StoreFormat store = StoreFormat::kDirectory;
  TileLayout layout{256, 1};                 ///< N a power of two in [64, 1024], B in [1, 4]
  std::optional<int> max_level;              ///< unset: ChooseMaxLevel
  bool imagery = false;                      ///< the input's kind (RasterSpec::imagery)
  TileDataType elevation_type = TileDataType::kFloat32;  ///< elevation: kFloat32 or kInt16
  TileEncoding encoding = TileEncoding::kZstd;           ///< kPng for rgba8 and int16
  double scale = 1, offset = 0;              ///< int16: value = code * scale + offset
  ResampleOptions resample;                  ///< filter and accuracy; `threads` ignored
  int threads = 0;                           ///< worker threads; 0 = all cores
  bool force = false;                        ///< replace an existing output
  bool resume = false;                       ///< finish an interrupted build
  /// Interiors of one level are kept in memory up to this many bytes, else
  /// in a temporary file in the staging directory.
  std::size_t memory_budget = std::size_t(256) << 20;
  std::string input_path;                    ///< for the manifest's name, size and checksum
  /// Called (serialised) as tiles finish; may be empty.
  std::function<void(const BuildProgress&)> progress;

  /// The tile format these options give.
  TileFormat tile_format() const;
  /// Throws std::invalid_argument with a message naming the option (tile
  /// size not a power of two in [64, 1024], border outside [1, 4], max level
  /// outside [0, 20], an encoding that cannot hold the data type, int16
  /// scale not positive, threads < 0, force with resume).
  void Validate() const;
};

/// Where the time of a build went, seconds summed over worker threads.
struct BuildTimings {
  /// Resampling the deepest level, box-filtering coarser ones, assembling
  /// tiles with their borders, encoding, and storing (incl. the final pack).
  double resample = 0, mip = 0, borders = 0, encode = 0, write = 0;
  double wall = 0;  ///< elapsed seconds of the whole build
};

/// What BuildPyramid did.
struct BuildResult {
  PyramidManifest manifest;
  bool chosen_level = false;          ///< max level chosen automatically
  std::uint64_t tiles_written = 0;    ///< encoded and stored by this run
  std::uint64_t tiles_skipped = 0;    ///< found complete by --resume
  std::uint64_t pixels = 0;           ///< stored pixels of all tiles, border included
  BuildTimings timings;
  bool already_complete = false;      ///< --resume found a finished pyramid
};

/// The staging location of a build of `output`: `output` + ".partial".
std::string StagingPath(const std::string& output);

/// Builds the pyramid of `source` on `body` under `mapping` (see the header
/// comment). Errors: std::invalid_argument for invalid options or an output
/// that exists without force/resume (the message says which), InputError
/// when the input cannot be read (the staging directory is removed unless
/// resuming), std::runtime_error when the output cannot be written.
BuildResult BuildPyramid(const RasterSource& source, const Body& body, const Mapping& mapping,
                         const PyramidBuildOptions& options);

/// A value read from a pyramid at a place.
struct PyramidSample {
  PixelLocation location;      ///< tile and pixel position (border included)
  bool present = false;        ///< the pyramid has the tile
  bool valid = false;          ///< some tap has data
  /// Elevation: one value (data units). Imagery: R, G, B as 8-bit sRGB (or
  /// linear) codes, interpolated in linear light when sRGB, and alpha 0..255.
  std::vector<double> values;
};

/// Reads values out of a pyramid at many places, keeping the last few
/// decoded tiles (nearby places share them). Not thread-safe: one per
/// thread; the store must outlive it.
class PyramidSampler {
 public:
  /// A sampler of `store`, keeping up to `cached_tiles` decoded tiles.
  /// Throws InputError if the manifest's body or mapping is invalid.
  explicit PyramidSampler(const TileStore& store, std::size_t cached_tiles = 16);
  /// The value at geodetic (lat, lon) degrees and `level` (unset: the
  /// maximum): bilinear between the four stored pixel centres around the
  /// place, which lie within one tile thanks to its border (so the result
  /// is continuous across tile and face edges), renormalised over taps with
  /// data. Throws std::invalid_argument for a bad place or a level the
  /// pyramid lacks, InputError for a tile that does not decode.
  PyramidSample Sample(double lat, double lon, std::optional<int> level = std::nullopt);

 private:
  const TileStore& store_;
  Body body_;
  Mapping mapping_;
  std::size_t capacity_;
  // Most recently used first: (tile id, decoded tile or null when absent).
  std::vector<std::pair<std::uint64_t, std::shared_ptr<const TileImage>>> cache_;
};

/// PyramidSampler(store).Sample(lat, lon, level), for one-off reads.
PyramidSample SamplePyramid(const TileStore& store, double lat, double lon,
                            std::optional<int> level = std::nullopt);

/// One fault found by VerifyPyramid.
struct VerifyFault {
  std::string message;  ///< one line naming the tile or manifest field and the problem
};

/// Checks a pyramid: the manifest is consistent (levels, counts, value
/// range), exactly the tiles its coverage calls for are present
/// (PyramidTiles; all tiles for a global pyramid; each tile's parent), every
/// tile decodes at the manifest's size, every
/// border equals the neighbours' interior samples it copies, and recorded
/// value ranges match the tiles. Returns the faults (empty when sound); at
/// most `max_faults` are collected.
std::vector<VerifyFault> VerifyPyramid(const TileStore& store, std::size_t max_faults = 100);

}  // namespace planet
