// libplanet, private: a mosaic's pieces on one grid read as one raster
// (mosaic.cc). A run is inputs consecutive in priority whose pixels lie on
// one lattice (equal steps, origins a whole number of pixels apart) and that
// share a vertical datum; its raster places each piece at its pixels and
// gives, per pixel, the highest-priority piece with a valid pixel there. A
// filter reading the run reads across the cuts as it reads within one
// file: the pieces of a file build what the file builds (VRT semantics).
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "planet/mosaic.h"
#include "planet/raster.h"

namespace planet::detail {

/// Where a run's pieces lie and how its raster holds them.
struct MosaicRun {
  /// The inputs of the run, highest priority first.
  std::vector<std::size_t> inputs;
  /// Per input (in `inputs` order): the raster column and row of its pixel
  /// (0, 0). With a period, the input's columns continue modulo it.
  std::vector<long long> column, row;
  /// Per input: the columns and rows of it that the raster holds (with a
  /// period, at most a period of columns: a global file's columns past it
  /// are never read, as in the file itself).
  std::vector<int> width, height;
  /// Columns in 360 degrees when the run's raster wraps (its pieces cover
  /// every longitude), else 0.
  int period = 0;
  /// Whether blocks hold the pieces' samples as the files have them (equal
  /// decoding, and a nodata value where no piece covers a pixel); else
  /// float32 values, NaN where no piece has data.
  bool raw = true;
  /// The run's raster and where it lies (extent: the pieces' union box).
  MosaicInputInfo info;
};

/// The runs of `infos` in priority order (`by_priority`, winner first):
/// each input joins the run of the input ranked just above it when it lies
/// on that run's grid (its first input's steps within 1e-9 of theirs, its
/// origin within 1e-6 pixel of a whole pixel of it, longitudes modulo 360
/// degrees), has its channels, imagery and sRGB, and its vertical datum.
std::vector<MosaicRun> FindRuns(const std::vector<MosaicInputInfo>& infos,
                                const std::vector<std::size_t>& by_priority);

/// The raster of `run` (at least two inputs): its blocks filled from the
/// inputs that `acquire` opens (the mosaic's Acquire), lowest priority
/// first, each writing its valid pixels; `cache_bytes` for its blocks.
std::shared_ptr<const RasterSource> MakeRunSource(
    std::shared_ptr<const MosaicRun> run,
    std::function<std::shared_ptr<const RasterSource>(std::size_t)> acquire,
    std::size_t cache_bytes);

}  // namespace planet::detail
