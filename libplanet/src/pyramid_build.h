// libplanet, private: the parts of a pyramid build that the single-process
// build (pyramid.cc), a partition and the merge (pyramid_partition.cc)
// share: what a build derives from its input and options, the interiors of
// one level, and the one level loop that turns interiors into stored tiles.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "planet/mosaic.h"
#include "planet/pyramid.h"
#include "planet/store.h"

namespace planet::detail {

/// The staged copy of a build's options, in the staging directory: what a
/// resume, a partition and the merge compare.
inline constexpr const char* kBuildOptionsName = "build.json";

/// Everything a build derives from its input and options before any tile is
/// made (PrepareBuild).
struct BuildSetup {
  const RasterMosaic* mosaic = nullptr;       ///< the input (one raster: a mosaic of one)
  std::shared_ptr<const MosaicTileIndex> index;  ///< the inputs meeting each deepest-level tile
  TileFormat format;                          ///< every tile's format
  int channels = 1;                           ///< interior channels (imagery: the input's 1..4)
  bool alpha = false;                         ///< imagery whose last channel is alpha
  int max_level = 0;                          ///< L
  std::vector<std::vector<TileKey>> tiles;    ///< PyramidTiles: tiles[l] sorted by id
  PyramidManifest manifest;                   ///< all but the value range
  bool chosen_level = false;                  ///< L chosen by ChooseMaxLevel
};

/// The CRC-32 (8 hex digits) and size of the file at `path`. Throws
/// InputError when it cannot be read.
std::string FileCrc32(const std::string& path, std::uint64_t* size);

/// BuildPyramid after PrepareBuild: the staging, resume and level loop of a
/// single-process build, or BuildPartition.
BuildResult RunBuild(const Body& body, const Mapping& mapping, const PyramidBuildOptions& options,
                     BuildSetup setup, std::chrono::steady_clock::time_point start);

/// Checks the input against the options (channels, kind) and derives the
/// build's tiles (MosaicTileIndex) and manifest: every input with its size
/// and CRC-32, the coverage, and the build record (build_record.h). Throws
/// InputError for an input that does not fit the options or cannot be
/// read. `mosaic` must outlive the setup.
BuildSetup PrepareBuild(const RasterMosaic& mosaic, const Body& body, const Mapping& mapping,
                        const PyramidBuildOptions& options);

/// The interiors of one level: `count` slots of `floats` each, in memory or,
/// past the budget, in an unlinked temporary file in `dir` (so that nothing
/// is left behind however the process ends). Write and Read of distinct
/// slots may run on many threads. A slot holds what was last written to it
/// (unspecified before the first Write).
class InteriorStore {
 public:
  InteriorStore(std::size_t count, std::size_t floats, std::size_t budget,
                const std::filesystem::path& dir);
  ~InteriorStore();
  InteriorStore(const InteriorStore&) = delete;
  InteriorStore& operator=(const InteriorStore&) = delete;

  /// Floats per slot.
  std::size_t floats() const { return floats_; }
  /// Stores `floats()` floats from `data` in `slot`.
  void Write(std::size_t slot, const float* data);
  /// The floats of `slot`: a view into memory, or read into `buffer`.
  const float* View(std::size_t slot, std::vector<float>& buffer) const;
  /// Copies the floats of `slot` to `data`.
  void Read(std::size_t slot, float* data) const;

 private:
  std::size_t floats_;
  // In memory: anonymous pages, first touched by Write on the workers, as
  // transparent huge pages where the kernel gives them (a 4 KiB page's
  // first touch costs ~10 us on a virtual machine: 2.7 s per GB).
  float* memory_ = nullptr;
  std::size_t mapped_bytes_ = 0;
  int fd_ = -1;
};

/// One level of the loop: the tiles whose interiors it computes, and which
/// of them it also encodes and stores (the others are a partition's halo:
/// neighbours whose interiors only feed the stored tiles' borders and the
/// next level's halo).
struct LevelWork {
  int level = 0;                              ///< the level, 0..L
  const std::vector<TileKey>* keys = nullptr; ///< sorted by id
  std::vector<char> store;                    ///< per key; empty: store every key
  /// Whether keys[k] is encoded and stored.
  bool stores(std::size_t k) const { return store.empty() || store[k] != 0; }
};

/// Tiles whose interiors are known already (`add`): every tile of `store`
/// but those in `changed` (per level, sorted) holds the interior the build
/// would give it, so the loop decodes it (InteriorFromTile) instead of
/// resampling or assembling it.
struct KnownInteriors {
  const TileStore* store = nullptr;
  const std::vector<std::vector<TileKey>>* changed = nullptr;
  std::string name;  ///< the pyramid, for errors
};

/// What the level loop works with.
struct LevelContext {
  /// The input, and the inputs meeting each deepest-level tile; null when
  /// the loop starts from interiors (a merge).
  const RasterMosaic* mosaic = nullptr;
  const MosaicTileIndex* index = nullptr;
  const Body* body = nullptr;            ///< with mosaic: the body and mapping resampled onto
  const Mapping* mapping = nullptr;
  ResampleOptions resample;              ///< `threads` ignored (one per tile)
  TileFormat format;
  int channels = 1;                      ///< interior channels
  bool alpha = false;                    ///< imagery with alpha (mips weight colour by it)
  bool srgb = false;                     ///< imagery stored sRGB-encoded
  TileWriter* writer = nullptr;          ///< where stored tiles go (Has: kept by a resume)
  int threads = 1;                       ///< workers, >= 1
  std::size_t memory_budget = 0;         ///< per level, bytes (InteriorStore)
  std::filesystem::path temp_dir;        ///< for interiors past the budget
  std::function<void(const BuildProgress&)> progress;  ///< may be empty
  std::optional<KnownInteriors> known;   ///< set: `add`'s unchanged tiles
};

/// The level loop's context for building `setup` (its mosaic, which may be
/// null for a merge) with the options `o` (single build, partitions and
/// add alike): tiles go to `writer`, interiors past `o.memory_budget` to a
/// temporary file in `temp_dir`.
LevelContext BuildLevelContext(const Body& body, const Mapping& mapping,
                               const PyramidBuildOptions& o, const BuildSetup& setup,
                               TileWriter& writer, const std::filesystem::path& temp_dir);

/// The level loop (pyramid.h's header comment, steps 2 to 5). A resampled
/// first level gets every tile's edge strips first (ResamplePixels; float32
/// tiles a resume finds complete are decoded instead); a first level above
/// given finer interiors is assembled from them. Then, level by level, one
/// pass takes each tile's interior (resampled whole, or assembled by the
/// level before), box-filters it 2 x 2 (nodata-aware) into its parent's
/// quarter of the next level, fills its border from the neighbours' edge
/// strips, encodes it and writes it (tiles the writer has are kept; halo
/// tiles are not stored). A tile's bytes depend only on the interiors of
/// itself and its neighbours.
class LevelLoop {
 public:
  /// A loop over `context`; progress counts `to_resample` tiles to
  /// resample and `to_store` to store, over all levels Run is given.
  LevelLoop(LevelContext context, std::uint64_t to_resample, std::uint64_t to_store);

  /// Runs `levels` in order, deepest first, each one level above the last.
  /// The first level resamples the input when `finer` is null, else mips
  /// `finer`, the interiors of `finer_keys` one level deeper. Returns the
  /// last level's interiors. Throws what resampling and writing throw.
  std::unique_ptr<InteriorStore> Run(const std::vector<LevelWork>& levels,
                                     const std::vector<TileKey>* finer_keys,
                                     std::unique_ptr<InteriorStore> finer);

  /// The value range of every tile stored or kept so far (elevation; NaN
  /// for imagery), in level then id order.
  const std::vector<std::pair<TileKey, TileValueRange>>& ranges() const { return ranges_; }
  std::uint64_t written() const { return written_; }  ///< tiles encoded and stored
  std::uint64_t skipped() const { return skipped_; }  ///< tiles the writer had already
  /// Thread-seconds per phase so far (wall unset).
  BuildTimings timings() const;

 private:
  struct Clocks;
  // Resamples the pixels of `rects` (all when empty) of `key`'s interior
  // from the inputs meeting it, each with the value the whole tile gives it.
  void ResampleInterior(const TileKey& key, std::span<const PixelRect> rects, float* out) const;
  // Whether `key`'s interior is known (c_.known), then decoded into `out`.
  bool KnownInterior(const TileKey& key, float* out) const;
  LevelContext c_;
  BuildProgress progress_;
  std::vector<std::pair<TileKey, TileValueRange>> ranges_;
  std::uint64_t written_ = 0, skipped_ = 0;
  std::shared_ptr<Clocks> clocks_;
};

/// Whether tiles of `format` hold exactly the interiors a build of
/// `channels`-channel interiors used (RoundToStored rounds them so): every
/// elevation format, and imagery without alpha (1 or 3 channels). A resume
/// and an add then read such tiles back instead of resampling them.
bool TilesHoldInteriors(const TileFormat& format, int channels);

/// Rounds an interior (n x n x `channels` floats) to what its stored tile
/// decodes to (RoundToStoredValues, RoundToRgba8Codes); only for formats
/// where TilesHoldInteriors.
void RoundToStored(const TileFormat& format, int channels, bool srgb, std::span<float> interior);

/// The interior of decoded tile `tile` (n x n x `channels` floats, rows top
/// to bottom) into `interior`: elevation values as they are; imagery codes
/// as Rgba8CodeValue, alpha 0 as no data. Only where TilesHoldInteriors.
void InteriorFromTile(const TileFormat& format, int channels, bool srgb, const TileImage& tile,
                      float* interior);

/// Sets the manifest's value range from `ranges` and finishes the staged
/// build into `output` (TileWriter::Finish); a directory pyramid then loses
/// the staged build options (build.json stays in the staging directory
/// until the final rename, so that a build killed while finishing
/// resumes). Returns the seconds it took.
double FinishPyramid(PyramidManifest& manifest, TileWriter& writer,
                     const std::vector<std::pair<TileKey, TileValueRange>>& ranges,
                     const std::string& output);

/// Builds partition `options.partition` of the build `setup` describes
/// (pyramid_partition.cc); BuildPyramid's partitioned path. `start` is when
/// BuildPyramid began.
BuildResult BuildPartition(const Body& body, const Mapping& mapping,
                           const PyramidBuildOptions& options, BuildSetup setup,
                           std::chrono::steady_clock::time_point start);

/// The whole file at `path` as text; empty when it cannot be read.
std::string ReadTextFile(const std::filesystem::path& path);

}  // namespace planet::detail
