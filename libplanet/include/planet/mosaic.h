// libplanet: many input rasters as one (a mosaic).
//
// Real terrain comes as many files: thousands of SRTM tiles, a global base
// plus regional high-resolution patches. A RasterMosaic is an ordered set of
// georeferenced rasters of any sizes and resolutions, all of one kind (all
// elevation or all imagery with the same channel count).
//
// Priority. Where inputs overlap, a rank decides (MosaicPriority): by
// default later inputs win; with kResolution the finest input (smallest
// pixel angle, min of its latitude and longitude steps) wins, equal ones
// by order (later first). Per output pixel, the inputs are taken in rank
// order and the first whose resampled value is valid (not no data) gives the
// value: no data in one input lets the one beneath show through.
//
// Pieces on one grid (VRT semantics). Inputs consecutive in priority whose
// pixels lie on one lattice (equal steps, origins a whole number of pixels
// apart, longitudes modulo 360 degrees: SRTM tiles, map sheets, a file cut
// into pieces) are read as one raster, a run: per input pixel, the
// highest-priority piece with a valid pixel there gives it, and every
// filter tap and footprint sample reads the piece under it, across cuts as
// within one file. A file cut into pieces on its grid builds exactly what
// the file builds. A run's blocks hold the pieces' own samples where they
// decode alike (type, nodata, scale and offset) and a pixel none covers can
// be told (a nodata value, or NaN), else float32 values.
//
// Seams between sources. Every source (an input on its own, or a run) is
// resampled over its own pixels (resample.h): an output pixel is valid in
// a source when the source pixel under it is, so two that abut leave no
// gap. Where their resolutions or origins differ, each side's filter
// renormalises over its own pixels near the cut, and an output pixel that
// both partly cover takes each in proportion to its coverage (the first
// takes what it covers, the next the rest): its value lies between the two
// sides' values there, with no step.
//
// Opening. Each input is opened once when the mosaic is made, to read and
// check its spec (and closed again past the open-file bound); its pixels are
// read on demand through a bounded set of open inputs (least recently used
// closed first), every open input having an equal share of one block-cache
// byte budget, so memory stays bounded however many inputs there are. When
// there are runs, half the budget goes to their rasters' blocks (shared
// equally) and half to the open inputs.
//
// Where inputs lie. MosaicTileIndex lists, per tile of one level, the
// inputs whose footprints meet it (TilesCoveringRect of each input's
// extent): a build touches only those, and a tile no input meets is no data
// without reading anything.
//
// Vertical datums (vertical.h). Each elevation input may declare its datum;
// the mosaic gives values on one output datum, converting per sample with
// the geoid grid resampled bilinearly onto the same pixels (h = H + N).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/raster.h"
#include "planet/resample.h"
#include "planet/tile.h"
#include "planet/vertical.h"

namespace planet {

/// Which input wins where inputs overlap.
enum class MosaicPriority : std::uint8_t {
  kLater,       ///< later inputs win (the default)
  kResolution,  ///< the finest input wins; equal resolutions: the later one
};

/// "later", "resolution".
const char* MosaicPriorityName(MosaicPriority priority);
/// The priority called `name`, if any.
std::optional<MosaicPriority> ParseMosaicPriority(std::string_view name);

/// One input of a mosaic.
struct MosaicInput {
  std::string path;  ///< as given (relative paths are relative to the working directory)
  VerticalDatum vertical = VerticalDatum::kUnspecified;  ///< elevation only
};

/// Options of RasterMosaic::Open.
struct MosaicOptions {
  /// How every input is opened. `cache_bytes` is the budget shared by all
  /// open inputs; `extent` applies to every input without georeferencing.
  RasterOpenOptions raster;
  MosaicPriority priority = MosaicPriority::kLater;
  /// The most inputs open at once (file handles, mapped files, caches);
  /// at least 1. An input in use by a thread stays open until it is done.
  std::size_t max_open = 64;
  /// The datum of the values the mosaic gives (elevation). Inputs on
  /// another declared datum are converted; unspecified inputs are not.
  VerticalDatum output_vertical = VerticalDatum::kUnspecified;
  /// The geoid grid for conversions (vertical.h); required when a
  /// conversion is needed, else unused.
  std::string geoid_path;
};

/// What one input is, read when the mosaic is made.
struct MosaicInputInfo {
  MosaicInput input;
  RasterSpec spec;
  Extent extent;        ///< west, south, east (may exceed 180), north, degrees
  bool global = false;  ///< spans 360 degrees of longitude (wrapping) and both poles
  double pixel_angle = 0;  ///< min(lat_step, lon_step), degrees
};

/// An ordered set of input rasters read as one (see the header comment).
/// Thread-safe: many threads may Acquire and resample at once.
class RasterMosaic {
 public:
  /// Opens the inputs (in order; at least one) to read and check their
  /// specs. Throws InputError naming the file and the problem: a file that
  /// cannot be opened (RasterSource::Open's errors), an input of another
  /// kind than the first (elevation vs imagery), another channel count, a
  /// vertical datum declared for imagery, a needed geoid grid missing or not
  /// usable (GeoidGrid::Open); std::invalid_argument for no inputs.
  static std::unique_ptr<RasterMosaic> Open(const std::vector<MosaicInput>& inputs,
                                            const MosaicOptions& options = {});
  /// The mosaic of one source that is open already (a RasterSource the
  /// caller made): its pixels are read through `source`, which is never
  /// reopened; `input` says what to record for it (`path`: the file whose
  /// size and CRC-32 a build records, usually source->spec().path) and its
  /// vertical datum. A source placed by RasterOpenOptions::extent gives
  /// the options that extent (unless they have one). Throws InputError as
  /// Open does for that input.
  static std::unique_ptr<RasterMosaic> Of(std::shared_ptr<const RasterSource> source,
                                          const MosaicInput& input,
                                          const MosaicOptions& options = {});
  ~RasterMosaic();

  /// Inputs, in the order given.
  std::size_t size() const { return infos_.size(); }
  const MosaicInputInfo& info(std::size_t i) const { return infos_[i]; }
  const MosaicOptions& options() const { return options_; }
  /// Whether the inputs are imagery (else elevation).
  bool imagery() const { return infos_.front().spec.imagery; }
  /// Channels of every input.
  int channels() const { return infos_.front().spec.channels; }
  /// The rank of input i: 0 wins over 1, and so on.
  std::size_t rank(std::size_t i) const { return rank_[i]; }
  /// Input indexes from the highest priority down.
  const std::vector<std::size_t>& by_priority() const { return by_priority_; }
  /// The index of the finest input (smallest pixel angle; the first such).
  std::size_t finest() const;
  /// The geoid grid, when a conversion needs one (else null).
  const GeoidGrid* geoid() const { return geoid_.get(); }
  /// VerticalShiftSign of input i to the output datum.
  int vertical_shift(std::size_t i) const;

  /// Input i, opened if it is not (closing the least recently used one past
  /// max_open). Throws InputError when it cannot be opened any more.
  std::shared_ptr<const RasterSource> Acquire(std::size_t i) const;

  /// The sources the mosaic resamples (see "Pieces on one grid"), from the
  /// highest priority down: each an input on its own or a run of inputs
  /// read as one raster.
  std::size_t source_count() const;
  /// The source that reads input i.
  std::size_t source_of(std::size_t i) const;
  /// The inputs source s reads, highest priority first.
  const std::vector<std::size_t>& source_inputs(std::size_t s) const;
  /// Source s as one raster: info(i) of an input on its own; for a run, its
  /// raster's spec (path: its first input's) and the box around its inputs.
  const MosaicInputInfo& source_info(std::size_t s) const;
  /// The raster of source s: Acquire of an input on its own, or the run's
  /// raster, whose blocks read its inputs through Acquire. Valid while the
  /// mosaic lives.
  std::shared_ptr<const RasterSource> AcquireSource(std::size_t s) const;

  /// Block cache statistics of input i, over all the times it was open.
  RasterCacheStats cache_stats(std::size_t i) const;
  /// How many times inputs were opened for their pixels (not counting
  /// Open's check), and the most that were open at once.
  std::size_t opens() const;
  std::size_t peak_open() const;

 private:
  RasterMosaic() = default;
  // Open's steps: describe and check one more input; then the geoid grid
  // and the ranks.
  void AddInput(const MosaicInput& input, const RasterSpec& spec);
  void Finish();
  MosaicOptions options_;
  std::vector<MosaicInputInfo> infos_;
  std::vector<std::size_t> rank_, by_priority_;
  std::unique_ptr<GeoidGrid> geoid_;
  // The open inputs (the library's LRU, at most max_open) and the counts
  // of those closed; shared with the sources' deleters.
  struct OpenInputs;
  std::shared_ptr<OpenInputs> open_;
  // The sources: runs of inputs on one grid and their rasters.
  struct Sources;
  std::unique_ptr<Sources> sources_;
  std::size_t input_cache_bytes_ = 0;  // the block cache of each open input
};

/// The inputs that meet each tile of one level, and the tiles each input
/// meets (a spatial index over the input footprints at tile granularity).
class MosaicTileIndex {
 public:
  /// The index of `mosaic`'s inputs over the tiles of `level`: per input the
  /// tiles PyramidTiles (pyramid.h) gives for its extent at that level (all
  /// tiles for a global input).
  MosaicTileIndex(const RasterMosaic& mosaic, const Body& body, const Mapping& mapping,
                  int level);
  /// The inputs meeting `tile` (of the index's level), highest priority
  /// first; empty when none does.
  std::vector<std::size_t> InputsOf(const TileKey& tile) const;
  /// Per level 0..level, the tiles input i meets and their ancestors, sorted.
  const std::vector<std::vector<TileKey>>& TilesOf(std::size_t i) const { return tiles_[i]; }
  /// The union over all inputs, per level, sorted by id.
  const std::vector<std::vector<TileKey>>& AllTiles() const { return all_; }
  int level() const { return level_; }

 private:
  const RasterMosaic& mosaic_;
  int level_;
  std::vector<std::vector<std::vector<TileKey>>> tiles_;
  std::vector<std::vector<TileKey>> all_;
  std::vector<std::size_t> global_;  // inputs meeting every tile, by priority
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> regional_;  // by priority
};

/// Fills `out` (as Resample's) with the mosaic resampled onto `grid` from
/// the sources of `inputs` (highest priority first; e.g.
/// MosaicTileIndex::InputsOf; a run is read whole where any of its inputs
/// is listed): per pixel the first source's value, where it covers it,
/// then the next's for the rest (see "Seams between sources"), converted to
/// the output vertical datum; NaN where none is valid. Sources after the
/// pixels are all covered are not read. With one source and no conversion
/// the values are exactly Resample's of its raster. With `rects`, only the pixels inside them are
/// written (the others are left alone), each with the value the whole grid
/// gives it (as ResamplePixels). Throws InputError if an input cannot be
/// read.
void ResampleMosaic(const RasterMosaic& mosaic, std::span<const std::size_t> inputs,
                    const Body& body, const Mapping& mapping, const FaceGrid& grid,
                    const ResampleOptions& options, float* out,
                    std::span<const PixelRect> rects = {});

}  // namespace planet
