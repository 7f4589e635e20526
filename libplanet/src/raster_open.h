// libplanet, private: the steps of opening a raster that its readers share
// (raster.cc: TIFF, JPEG, PNG, OpenImageIO; raster_gdal.cc: GDAL).
#pragma once

#include <memory>
#include <string>

#include "planet/raster.h"

namespace planet::detail {

/// Where `spec` (path, size, type and channels set; its own georeferencing
/// in spec.geo when `georeferenced`) lies and what it is: options.extent
/// replaces the georeferencing (with a warning where there was one), an
/// image without either is refused; imagery per options.imagery (uint8
/// only) or by default for uint8 with 3 or 4 channels, sRGB per
/// options.linear_light. Throws InputError naming the file.
void PlaceRaster(RasterSpec& spec, bool georeferenced, const RasterOpenOptions& options);

/// `path` read through GDAL's module (gdal_module.h) when the module loads
/// and GDAL opens the file as a raster; null otherwise (another reader may
/// take it). Throws InputError naming the file for a raster GDAL opens but
/// libplanet cannot use (a source it names that is missing, a projected
/// CRS, a rotated transform, an unusable size or band count).
std::unique_ptr<RasterSource> OpenWithGdal(const std::string& path,
                                           const RasterOpenOptions& options);

}  // namespace planet::detail
