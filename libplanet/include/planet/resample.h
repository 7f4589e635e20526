// libplanet: resampling an equirectangular raster onto cube faces.
//
// For each output pixel of a face grid, the chain of coords.h runs backwards:
// image (s, t) -> adjusted (face, u', v') (unfolded across face edges for
// tile borders) -> Mapping::Inverse -> standard (u, v) -> direction -> Body
// -> geodetic (lat, lon) -> raster pixel coordinates -> a filtered value.
//
// Coordinates. Output rows are worked in chunks of 128; a chunk's pixel
// centres are covered by cells at most 128 columns wide that never straddle
// the face's edges, middle lines or diagonals (where the coordinates have
// kinks: QSC's, Everitt's |w|). In a cell, input coordinates follow the
// biquadratic through the exact chain at its corners, edge midpoints and
// centre where the exact chain at the 16 other points of the 5 x 5 grid of
// its halves and quarters agrees with it within half of
// ResampleOptions::max_coordinate_error (0.01 input pixel by default; the
// half leaves room for the residual between the check points); otherwise the
// cell splits into four, down to cells under 8 pixels a side, whose rows
// interpolate along the row alone: the exact chain at both ends and the
// middle of runs of 64 pixels and the quadratic through them where the
// quarter points agree with it (likewise within half the error), else each
// half alike, down to runs of 4 computed exactly (near the poles, ...).
// Cells past a face edge (tile borders) go row by row at once; cells crossing
// a diagonal split until under 64 columns wide and then go row by row (runs
// on either side of the diagonal). So the exact chain runs about 25 times
// per 128 x 129 pixels.
//
// Filtering. Where an output pixel covers less than 1.5 input pixels along
// both of its axes, the value is the chosen point filter at the pixel centre.
// Where it covers more (coarse outputs, and near the poles in longitude) the
// value is the mean of n_a x n_b point samples spread evenly over the pixel's
// footprint (the parallelogram spanned by the steps to the neighbouring pixel
// centres), n along each axis being the extent in input pixels rounded to the
// nearest integer (at most ResampleOptions::max_supersample): a box filter
// over the footprint, so nothing aliases.
//
// No data. Input pixels that are nodata, non-finite, or outside the raster
// never contribute: filters renormalise their weights over the valid
// neighbours (bicubic falls back to bilinear when a tap is missing). An
// output sample is valid when the input pixel under it is valid, so coverage
// follows the input pixels' own area and nodata never bleeds into values.
// Invalid output pixels are NaN in every channel.
//
// Values: elevation in its own units (scale/offset applied), float; sRGB
// imagery in linear light (see RasterBlock), alpha un-premultiplied on
// output. Output is identical whatever the thread count.
#pragma once

#include <functional>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "planet/body.h"
#include "planet/coords.h"
#include "planet/mapping.h"
#include "planet/raster.h"

namespace planet {

/// Point filters.
enum class ResampleFilter { kNearest, kBilinear, kBicubic };

/// "nearest", "bilinear", "bicubic".
const char* ResampleFilterName(ResampleFilter filter);
/// The filter called `name`, if any.
std::optional<ResampleFilter> ParseResampleFilter(std::string_view name);

/// A regular grid of output pixels on one face, in image coordinates (s, t)
/// (coords.h step 6): pixel (i, j) covers s in [s0 + i step, s0 + (i+1) step)
/// and t likewise from t0. The grid may extend past [0, 1] (tile borders):
/// those pixels lie on the neighbouring faces (UnfoldAdjusted).
struct FaceGrid {
  Face face = 0;
  double s0 = 0, t0 = 0;  ///< image coordinates of the grid's top-left corner
  double step = 1;        ///< pixel side in s and t
  int width = 1, height = 1;

  /// The whole face at size x size pixels.
  static FaceGrid WholeFace(Face face, int size) {
    return {face, 0.0, 0.0, 1.0 / size, size, size};
  }
};

/// Options of Resample.
struct ResampleOptions {
  ResampleFilter filter = ResampleFilter::kBilinear;
  int threads = 0;           ///< worker threads; 0 = all cores
  int max_supersample = 16;  ///< cap on samples per output pixel axis
  /// Largest error, in input pixels, allowed where input coordinates are
  /// interpolated along output rows instead of computed through the exact
  /// chain (0: every pixel exact). GDAL's gdalwarp defaults to 0.125.
  double max_coordinate_error = 0.01;
};

/// Fills `out` (grid.width * grid.height * channels floats, channel-
/// interleaved, rows top to bottom) with `source` resampled onto `grid`
/// through `mapping` on `body`. Throws InputError if the raster cannot be read.
void Resample(const RasterSource& source, const Body& body, const Mapping& mapping,
              const FaceGrid& grid, const ResampleOptions& options, float* out);


/// Receives finished rows [row0, row1) of a grid from ResampleRows: `values`
/// holds (row1 - row0) * width * channels floats laid out as Resample's
/// `out` (row row0 first), valid only during the call. Called from the
/// worker threads, several at once and in no particular order; every row
/// comes exactly once. An exception thrown here stops the resampling and is
/// rethrown by ResampleRows.
using ResampleSink = std::function<void(int row0, int row1, const float* values)>;

/// Resample, handing the rows to `sink` as they are finished instead of
/// filling one buffer (so that a whole face need never be in memory, and the
/// caller can encode them on the worker threads). The values are those
/// Resample gives.
void ResampleRows(const RasterSource& source, const Body& body, const Mapping& mapping,
                  const FaceGrid& grid, const ResampleOptions& options, const ResampleSink& sink);

/// A rectangle of grid pixels: columns [x0, x1), rows [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// Resample for the grid pixels inside `rects` only: each gets exactly the
/// value (the same bits) Resample of the whole grid gives it, into `out`
/// laid out as Resample's (other pixels are left as they are). Costs about
/// the share of the grid the rectangles cover, plus the coordinate cells
/// they touch: for a pyramid tile's edge strips, ahead of its interior.
void ResamplePixels(const RasterSource& source, const Body& body, const Mapping& mapping,
                    const FaceGrid& grid, const ResampleOptions& options,
                    std::span<const PixelRect> rects, float* out);

/// Resample, also writing each output pixel's coverage into
/// coverage[0 .. width * height) (rows top to bottom): the fraction of the
/// point samples its value stands for that are valid, in [0, 1]. A
/// point-sampled pixel covers 1 where valid and 0 where NaN; a footprint
/// mean covers its valid samples over its na x nb samples (less than 1
/// along a raster's edge or no data). The values are exactly Resample's.
/// Mosaics (mosaic.h) fill what one input leaves uncovered from the next.
/// With `rects` (PixelRect, above), only their pixels are written, with
/// ResamplePixels' values.
void ResampleCoverage(const RasterSource& source, const Body& body, const Mapping& mapping,
                      const FaceGrid& grid, const ResampleOptions& options, float* out,
                      float* coverage, std::span<const PixelRect> rects = {});

/// Convenience: the result as a vector.
std::vector<float> Resample(const RasterSource& source, const Body& body,
                            const Mapping& mapping, const FaceGrid& grid,
                            const ResampleOptions& options = {});

}  // namespace planet
