// Reading GeoTIFF georeferencing and GDAL's metadata tags with libgeotiff and
// libtiff (OpenImageIO exposes none of it). Private to the library.
#pragma once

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

/// Reads the georeferencing of the TIFF at `path` (width x height pixels)
/// and checks that its strips or tiles lie inside the file. Throws
/// InputError for a projected CRS, a rotated or sheared transform, a
/// non-positive pixel size or a truncated file.
GeoTiffInfo ReadGeoTiff(const std::string& path, int width, int height);

}  // namespace planet::detail
