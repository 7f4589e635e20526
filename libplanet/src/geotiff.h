// Reading GeoTIFF georeferencing and GDAL's metadata tags with libgeotiff and
// libtiff (OpenImageIO exposes none of it). Private to the library.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "planet/raster.h"

namespace planet::detail {

struct GeoTiffInfo {
  bool georeferenced = false;  ///< the file has a usable model transform
  GeoReference geo;            ///< in pixel-is-area convention
  std::optional<double> nodata;
  double scale = 1, offset = 0;
};

/// What ScanTiffDirectory found in a TIFF's first image directory.
struct TiffDirectoryScan {
  bool read = false;  ///< the directory lies inside the file and was read
  std::uint64_t width = 0, height = 0;  ///< ImageWidth, ImageLength (0 if absent)
};

/// Turns off libtiff's printing of warnings and errors to stderr (once, for
/// the process): libplanet turns failures into one InputError instead.
void SilenceLibtiff();

/// Reads the first image directory of the TIFF at `path` byte by byte
/// (classic TIFF and BigTIFF, either byte order), before libtiff and
/// OpenImageIO see it, because both silently skip a tag of the wrong type
/// or refuse the file with a vague message. Throws InputError naming the
/// tag when a tag libplanet relies on (image size and sample layout,
/// GeoTIFF georeferencing, GDAL nodata and metadata) has a type the TIFF 6.0
/// or GeoTIFF 1.1 specification does not allow for it. A directory that
/// cannot be read is not an error here (`read` is false): opening the file
/// reports it.
TiffDirectoryScan ScanTiffDirectory(const std::string& path);

/// Reads the georeferencing of the TIFF at `path` (width x height pixels)
/// and checks that its strips or tiles lie inside the file. Throws
/// InputError for a projected CRS, a rotated or sheared transform, a
/// non-positive pixel size or a truncated file.
GeoTiffInfo ReadGeoTiff(const std::string& path, int width, int height);

}  // namespace planet::detail
