// A RasterSource read through GDAL's module (gdal_module.h): what GDAL
// says the raster is (size, bands, type, geotransform and CRS, nodata,
// scale and offset) turned into a RasterSpec, and its pixels given block by
// block (RasterSource::FromReader) from one GDAL dataset in turn.
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "gdal_module.h"
#include "geotiff.h"
#include "raster_open.h"
#include "raster_tiff.h"

namespace planet::detail {
namespace {

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// One dataset, read by one thread at a time; closed with the last block
// reader that holds it.
struct GdalFile {
  const GdalApi* api = nullptr;
  GdalReader* reader = nullptr;
  std::mutex mutex;
  ~GdalFile() {
    if (reader) api->close(reader);
  }
};

// The geotransform of a geographic CRS as a GeoReference (pixel-is-area:
// GDAL's transform names the corner of pixel (0, 0)).
GeoReference GeoOf(const std::string& path, const GdalRasterInfo& info) {
  const double* t = info.transform;
  if (t[2] != 0 || t[4] != 0) {
    throw InputError(Quote(path) + ": rotated or sheared geotransform (terms " + std::to_string(t[2]) +
                     ", " + std::to_string(t[4]) +
                     ") is not supported: libplanet reads north-up latitude/longitude grids");
  }
  const double u = info.angular_units;
  GeoReference g;
  g.west = t[0] * u;
  g.north = t[3] * u;
  g.lon_step = t[1] * u;
  g.lat_step = -t[5] * u;
  g.crs = info.crs == GdalRasterInfo::Crs::kGeographic ? info.crs_name
                                                       : "none given (read as latitude/longitude)";
  g.crs_semi_major = info.semi_major;
  g.crs_semi_minor = info.semi_minor;
  if (!(std::isfinite(g.lon_step) && std::isfinite(g.lat_step) && std::isfinite(g.west) &&
        std::isfinite(g.north)) ||
      !(g.lon_step > 0) || !(g.lat_step > 0)) {
    throw InputError(Quote(path) + ": unusable pixel size (" + std::to_string(g.lon_step) + ", " +
                     std::to_string(g.lat_step) +
                     " degrees): libplanet needs positive steps, west to east and north to south");
  }
  const double south = g.north - info.height * g.lat_step;
  if (g.north > 90 + g.lat_step || south < -90 - g.lat_step ||
      info.width * g.lon_step > 360 + 2 * g.lon_step) {
    throw InputError(Quote(path) + ": georeferencing covers latitudes " + std::to_string(south) +
                     " to " + std::to_string(g.north) + " and " +
                     std::to_string(info.width * g.lon_step) +
                     " degrees of longitude: not a latitude/longitude grid");
  }
  return g;
}

}  // namespace

std::unique_ptr<RasterSource> OpenWithGdal(const std::string& path,
                                           const RasterOpenOptions& options) {
  const GdalApi* api = nullptr;
  try {
    api = &Gdal();
  } catch (const std::runtime_error&) {
    return nullptr;  // no GDAL here: OpenImageIO may read the file
  }
  auto file = std::make_shared<GdalFile>();
  file->api = api;
  GdalRasterInfo info;
  std::string why;
  file->reader = api->open(path.c_str(), &info, &why);
  if (!file->reader && !info.driver.empty()) {
    throw InputError(Quote(path) + ": corrupt or truncated " + info.driver + " file (" + why + ")");
  }
  if (!file->reader) return nullptr;

  if (!info.missing_file.empty()) {
    throw InputError(Quote(path) + " names " + Quote(info.missing_file) +
                     ", which is missing or unreadable");
  }
  if (info.width <= 0 || info.height <= 0 || info.width > internal::kMaxSide ||
      info.height > internal::kMaxSide ||
      static_cast<long long>(info.width) * info.height > internal::kMaxPixels) {
    throw InputError(Quote(path) + ": unusable size " + std::to_string(info.width) + " x " +
                     std::to_string(info.height) + " pixels (each side must be 1.." +
                     std::to_string(internal::kMaxSide) + ", at most " +
                     std::to_string(internal::kMaxPixels) + " pixels in all)");
  }
  if (info.bands > 4) {
    throw InputError(Quote(path) + ": " + std::to_string(info.bands) +
                     " bands are not supported (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA)");
  }
  if (info.crs == GdalRasterInfo::Crs::kOther && !options.extent) {
    throw InputError(Quote(path) + ": projected CRS " + info.crs_name +
                     " is not supported: libplanet reads latitude/longitude (geographic) "
                     "rasters; reproject it to EPSG:4326 first (e.g. gdalwarp -t_srs EPSG:4326)");
  }
  RasterSpec spec;
  spec.path = path;
  spec.format = "gdal/" + info.driver;
  spec.width = info.width;
  spec.height = info.height;
  spec.channels = info.bands;
  switch (info.type) {
    case GdalType::kUInt8: spec.type = SampleType::kUInt8; break;
    case GdalType::kUInt16: spec.type = SampleType::kUInt16; break;
    case GdalType::kInt16: spec.type = SampleType::kInt16; break;
    case GdalType::kFloat32: spec.type = SampleType::kFloat32; break;
  }
  if (info.lossy && options.warn) {
    options.warn(Quote(path) + ": " + info.file_type + " samples are read as float32");
  }
  if (info.has_nodata) spec.nodata = info.nodata;
  spec.scale = info.scale;
  spec.offset = info.offset;
  const bool georeferenced = info.has_transform && !options.extent;
  if (georeferenced) spec.geo = GeoOf(path, info);
  PlaceRaster(spec, georeferenced, options);
  // A float32 read of a wider type: nodata as float32 compares (raster_block.h).
  if (spec.nodata && spec.type == SampleType::kFloat32) {
    spec.nodata = static_cast<double>(static_cast<float>(*spec.nodata));
  }
  RegionReader read = [file, path](int x0, int y0, int w, int h, unsigned char* out,
                                   std::size_t row_bytes) {
    std::string message;
    std::lock_guard lock(file->mutex);
    if (!file->api->read(file->reader, x0, y0, w, h, out, row_bytes, &message)) {
      throw InputError(Quote(path) + ": cannot read pixels of rows " + std::to_string(y0) + ".." +
                       std::to_string(y0 + h - 1) + " (" + message +
                       "): the file is corrupt or truncated");
    }
  };
  return RasterSource::FromReader(std::move(spec), std::move(read), options.cache_bytes);
}

}  // namespace planet::detail
