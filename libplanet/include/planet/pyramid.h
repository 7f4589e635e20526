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
//  2. at the maximum level resamples each tile's N x N interior (resample.h,
//     float, linear light for imagery): first only the edge strips of every
//     tile (ResamplePixels, the same bits as the whole interior), then each
//     whole interior, which goes straight through steps 3 to 5 (so the
//     deepest level's interiors are never stored);
//  3. computes each coarser level's interiors from the four children with
//     a 2 x 2 box filter that skips no-data (NaN only where all four are),
//     weighting colour by alpha, as the children come (kept in memory or,
//     past a memory budget, in a temporary file, with their edge strips);
//  4. fills each tile's border by copying the neighbouring tiles' interior
//     samples at the same level (BorderSource) from their edge strips,
//     across cube edges too, so that a border is bit-identical to the
//     neighbour's interior;
//  5. encodes each tile (store.h) and writes it through a TileWriter.
//
// Determinism: a tile's bytes depend only on the input and the options, not
// on the thread count or the order of work; tiles already complete in the
// staging location are kept by --resume, and the result is byte-identical to
// an uninterrupted build. A build may also run as N partitions (processes
// on any machines sharing the output, docs/cluster.md), each building whole
// subtrees plus the ring of neighbouring tiles their borders read, and a
// merge that builds the levels above: byte-identical to one process. (float32 tiles hold their interiors exactly, so a
// resume decodes the deepest level's complete tiles instead of resampling
// them; int16 and rgba8 interiors are resampled again.)
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/mosaic.h"
#include "planet/raster.h"
#include "planet/resample.h"
#include "planet/sample.h"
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

/// One share of a partitioned build (docs/cluster.md): partition `index` of
/// `count`, 1-based. Every partition of a build runs with the same input,
/// options and output, anywhere that sees the output's file system.
struct PyramidPartition {
  int index = 1;  ///< this partition, in [1, count]
  int count = 1;  ///< partitions of the build, in [1, kMaxPartitions]
  /// The level whose tiles are the units of work (whole subtrees down to the
  /// maximum level) dealt out to partitions; unset: PlanPartitions chooses.
  /// Must lie in [max(0, L - MaxPartitionDepth(layout)), L], L the maximum
  /// level, and be the same for every partition of a build.
  std::optional<int> unit_level;
  /// The most partitions one build may have.
  static constexpr int kMaxPartitions = 65536;
};

/// Parses "I/N" (decimal, 1 <= I <= N <= kMaxPartitions). Throws
/// std::invalid_argument with a message quoting `text`.
PyramidPartition ParsePartition(std::string_view text);

/// The deepest subtree a partition's unit may have, in levels: the largest d
/// with B 2^d <= N (layout's tile size N and border B). A tile's border
/// copies at most B pixels of each neighbour, which d levels deeper are at
/// most N pixels: within the neighbours of the unit's own deepest tiles, so
/// that a partition needs only a one-tile ring of its neighbours' work.
int MaxPartitionDepth(const TileLayout& layout);

/// How a partitioned build deals the tiles of a pyramid out: the tiles of
/// `unit_level` (the units) in id order, cut into `count` contiguous runs of
/// about equal weight, a unit's weight being the number of its descendants
/// at the maximum level that the pyramid has (its covered area). Partition
/// i (1-based) builds levels max..unit_level of the units
/// tiles[unit_level][first[i - 1], first[i]); the merge builds the levels
/// above. Deterministic: it depends only on the tile sets, layout and count.
struct PartitionPlan {
  int count = 1;       ///< partitions
  int unit_level = 0;  ///< the level of the units
  /// count + 1 indexes into tiles[unit_level]: partition i's units are
  /// [first[i - 1], first[i]). first[0] = 0, first[count] = the unit count.
  std::vector<std::size_t> first;
  /// Tiles at the maximum level of each partition's units (index i - 1).
  std::vector<std::uint64_t> weight;
};

/// The plan of a build of `tiles` (PyramidTiles) in `count` partitions.
/// The unit level, unless given, is the coarsest level at which there are
/// at least 8 units per partition, no coarser than max - MaxPartitionDepth
/// (the maximum level when no level has that many). Throws
/// std::invalid_argument for a count outside [1, kMaxPartitions] or a unit
/// level outside the range PyramidPartition::unit_level allows.
PartitionPlan PlanPartitions(const std::vector<std::vector<TileKey>>& tiles,
                             const TileLayout& layout, int count,
                             std::optional<int> unit_level = std::nullopt);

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
  /// Interiors of one level below the deepest (and their edge strips) are
  /// kept in memory up to this many bytes, else in a temporary file in the
  /// staging directory.
  std::size_t memory_budget = std::size_t(256) << 20;
  /// BuildPyramid of one RasterSource: the file the manifest records for it
  /// (its path, size and CRC-32: what `add` reopens); empty: the source's
  /// spec().path. Mosaics record their inputs' paths.
  std::string input_path;
  /// BuildPyramid of one RasterSource: the vertical datum of its heights,
  /// recorded in the manifest (nothing is converted). Mosaics take theirs
  /// from MosaicOptions.
  VerticalDatum vertical = VerticalDatum::kUnspecified;
  /// Set: build only this partition's share, into the shared staging
  /// location (docs/cluster.md); MergePyramidPartitions finishes the build.
  /// A partition always resumes its own earlier, interrupted run; `force`
  /// only lets it run while a finished pyramid is at `output` (the merge
  /// replaces it), and `resume` changes nothing.
  std::optional<PyramidPartition> partition;
  /// Called (serialised) as tiles finish; may be empty.
  std::function<void(const BuildProgress&)> progress;

  /// The tile format these options give.
  TileFormat tile_format() const;
  /// Throws std::invalid_argument with a message naming the option (tile
  /// size not a power of two in [64, 1024], border outside [1, 4], max level
  /// outside [0, 20], an encoding that cannot hold the data type, int16
  /// scale not positive, threads < 0, force with resume, a partition index
  /// outside [1, count]).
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
  /// --resume found a finished pyramid; for a partition: it was done already.
  bool already_complete = false;
  /// Partition builds: the plan, and how many of the tiles the partition
  /// computed belong to its neighbours (the ring it needs for its borders;
  /// computed at every level, never stored).
  std::optional<PartitionPlan> plan;
  std::uint64_t halo_tiles = 0;
};

/// The staging location of a build of `output`: `output` + ".partial".
std::string StagingPath(const std::string& output);

/// Where the partitions of a build of `output` keep their state (done
/// markers, the unit level's interiors, value ranges; for archives their
/// staged tiles): `output` + ".partitions", one directory "I-of-N" per
/// partition (docs/formats.md, "Partitioned builds").
std::string PartitionsPath(const std::string& output);

/// Builds the pyramid of `source` on `body` under `mapping` (see the header
/// comment): the pyramid of the mosaic of that one input (RasterMosaic::Of,
/// recorded as `options.input_path` with `options.vertical`), manifest and
/// tiles alike, so that AddToPyramid can add to it. Errors: std::invalid_argument for invalid options or an output
/// that exists without force/resume (the message says which), InputError
/// when the input cannot be read (the staging directory is removed unless
/// resuming), std::runtime_error when the output cannot be written.
BuildResult BuildPyramid(const RasterSource& source, const Body& body, const Mapping& mapping,
                         const PyramidBuildOptions& options);

/// Builds the pyramid of the mosaic `mosaic` (mosaic.h): as BuildPyramid
/// of one input, with these differences. The maximum level, unless given,
/// is ChooseMaxLevel of the finest input (coarser inputs feed it too, where
/// nothing finer covers them). The tiles are the union of every input's
/// (PyramidTiles of its extent; all for a global input). Each deepest-level
/// tile is resampled from the inputs that meet it (MosaicTileIndex), by
/// priority (ResampleMosaic); a tile no input meets is no data and reads
/// nothing. The manifest lists every input (path as given, size, CRC-32,
/// order, vertical datum, coverage) and the vertical datum of the heights.
/// BuildPyramid of one RasterSource is this of a mosaic of one input.
/// `options.input_path` and `options.vertical` are ignored. Partitions (options.partition) work as
/// for one input. Errors as BuildPyramid's.
BuildResult BuildPyramid(const RasterMosaic& mosaic, const Body& body, const Mapping& mapping,
                         const PyramidBuildOptions& options);

/// Options of AddToPyramid.
struct PyramidAddOptions {
  std::string pyramid;                 ///< a finished pyramid built through RasterMosaic
  std::vector<MosaicInput> inputs;     ///< the inputs to add, applied in this order
  int threads = 0;                     ///< worker threads; 0 = all cores
  std::size_t cache_bytes = std::size_t(512) << 20;  ///< input block cache budget
  std::size_t max_open = 64;           ///< inputs open at once (MosaicOptions::max_open)
  /// Interiors of one level in memory up to this many bytes, else in a
  /// temporary file in the staging directory.
  std::size_t memory_budget = std::size_t(256) << 20;
  /// Called (serialised) as tiles finish; may be empty.
  std::function<void(const BuildProgress&)> progress;
};

/// What AddToPyramid did.
struct AddResult {
  PyramidManifest manifest;             ///< the pyramid's manifest now
  std::vector<std::string> already_applied;  ///< inputs skipped: the pyramid has them
  bool changed = false;                 ///< something new was applied
  bool full_rebuild = false;            ///< the maximum level or tile format changed: all rebuilt
  std::uint64_t resampled = 0;          ///< deepest-level tiles resampled
  std::uint64_t tiles_written = 0;      ///< tiles encoded and stored anew
  std::uint64_t tiles_kept = 0;         ///< tiles whose bytes were taken over unchanged
  BuildTimings timings;
};

/// Adds inputs to a finished pyramid: the result is byte for byte the
/// pyramid BuildPyramid would build from the old inputs followed by the new
/// ones. Inputs whose size and CRC-32 equal one the pyramid has are skipped
/// (adding a file twice changes nothing). Every recorded input is reopened
/// by its recorded path and checked against its size and CRC-32. Only the
/// deepest-level tiles the new inputs meet (MosaicTileIndex) and their
/// ancestors get new interiors; those and the tiles whose borders copy from
/// them are encoded again; every other tile keeps its bytes (for float32
/// tiles, which hold interiors exactly, the neighbours' interiors are
/// decoded; int16 and rgba8 pyramids resample every deepest-level tile
/// again, as a resume does). When the maximum level would change (it was
/// chosen and a new input is finer) everything is rebuilt. The new pyramid
/// is staged in `pyramid` + ".adding" and replaces the old one only when
/// complete (TileWriter::Finish); an interrupted add is simply run again.
/// Errors: InputError for an unreadable pyramid or input, a recorded input
/// that is missing or changed (the message names it), an input that does
/// not fit the pyramid (kind, channels); std::invalid_argument for a pyramid
/// without an inputs list or no inputs; std::runtime_error for write
/// failures.
AddResult AddToPyramid(const PyramidAddOptions& options);

/// Options of MergePyramidPartitions.
struct PyramidMergeOptions {
  std::string output;               ///< the pyramid's final path, as the partitions had it
  /// The partition count to merge; unset: the one count that partitions of
  /// `output` were run with (an error if there are several).
  std::optional<int> partitions;
  int threads = 0;                  ///< worker threads; 0 = all cores
  bool force = false;               ///< replace a finished pyramid at `output`
  /// Interiors of one level in memory up to this many bytes, else in a
  /// temporary file in the staging directory.
  std::size_t memory_budget = std::size_t(256) << 20;
  /// Called (serialised) as tiles finish; may be empty.
  std::function<void(const BuildProgress&)> progress;
};

/// Finishes a partitioned build: checks that every partition of the count
/// is done and that they built the same input with the same options, takes
/// over their tiles, builds the levels above the unit level from the
/// partitions' saved interiors and finishes the pyramid as BuildPyramid
/// does (manifest, value ranges, archive packed in id order, staging moved
/// to `output`): byte-identical to a single-process build. Restartable: a
/// merge that died is simply run again. Errors: std::invalid_argument when
/// partitions are missing or not done (the message names them), disagree,
/// or `output` exists without force; std::runtime_error when the staged
/// state cannot be read or the output written.
BuildResult MergePyramidPartitions(const PyramidMergeOptions& options);

/// Where the partitions of one count stand.
struct PartitionSetStatus {
  int count = 0;              ///< N
  std::vector<char> started;  ///< started[i]: partition i + 1 has begun (its directory exists)
  std::vector<char> done;     ///< done[i]: partition i + 1 has finished
  /// The partitions done, of count.
  int done_count() const;
};

/// What is at and beside `output`: the finished pyramid, a staged build,
/// partitions of one or more counts.
struct PartitionedBuildStatus {
  bool finished = false;  ///< a pyramid is at `output`
  bool staged = false;    ///< a build is staged at StagingPath(output)
  std::vector<PartitionSetStatus> sets;  ///< by ascending count
};

/// Reads the state of the builds of `output` from the file system (cheap:
/// only directory entries; a partition is done when its done marker
/// exists). Throws std::filesystem::filesystem_error when the partitions'
/// directory cannot be listed.
PartitionedBuildStatus ReadPartitionedBuildStatus(const std::string& output);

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
