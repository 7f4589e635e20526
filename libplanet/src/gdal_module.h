// The boundary between libplanet and GDAL. Private to the library.
//
// Rasters that neither libtiff nor libplanet's JPEG and PNG readers take (a
// .vrt from gdalbuildvrt, SRTM .hgt, NetCDF and GMT grids such as GEBCO's,
// JPEG 2000, HDF5, ...) are read through GDAL. GDAL brings some 200 shared
// libraries, so, like OpenImageIO (oiio_module.h), it lives in a module,
// planet_gdal.so (gdal_module.cc), that libplanet loads with dlopen the
// first time a file needs it: `planet-tile query` and GeoTIFF builds never
// load it. The module exports this table through one C symbol,
// `planet_gdal_api`, and holds no state of its own beyond GDAL's (its block
// cache is capped at kGdalCacheBytes).
//
// Where the module is looked for, in order: $PLANET_GDAL_MODULE if set
// (then only there); the build tree's; <directory of the executable>/
// <bindir-to-libdir>/libplanet/planet_gdal.so; <libdir>/libplanet/.
#pragma once

#include <cstddef>
#include <string>

namespace planet::detail {

#ifndef PLANET_GDAL_ABI
#error "PLANET_GDAL_ABI is set by libplanet/CMakeLists.txt"
#endif
inline constexpr unsigned long long kGdalAbi = PLANET_GDAL_ABI;
inline constexpr const char* kGdalApiSymbol = "planet_gdal_api";

/// GDAL's own block cache, bytes: libplanet's block cache holds what it read.
inline constexpr std::size_t kGdalCacheBytes = std::size_t(64) << 20;

/// Sample types as libplanet asks GDAL for them (GDAL converts the rest).
enum class GdalType { kUInt8, kUInt16, kInt16, kFloat32 };

/// What GDAL reports of a raster dataset.
struct GdalRasterInfo {
  std::string driver;      ///< GDAL's short name ("VRT", "SRTMHGT", "netCDF", ...)
  int width = 0, height = 0, bands = 0;
  GdalType type = GdalType::kFloat32;  ///< the type libplanet reads it as
  std::string file_type;   ///< the file's own type name ("Int16", "Float64", ...)
  bool lossy = false;      ///< the file's type does not fit `type` exactly (Int32, Float64, ...)
  bool has_transform = false;
  double transform[6] = {0, 1, 0, 0, 0, 1};  ///< GDAL's geotransform (corner of pixel (0, 0))
  /// The CRS: none, geographic (latitude/longitude) or another (projected,
  /// geocentric, ...).
  enum class Crs { kNone, kGeographic, kOther } crs = Crs::kNone;
  std::string crs_name;    ///< "EPSG:4326", or the CRS's name
  double angular_units = 1;  ///< degrees per unit of a geographic CRS (1 for degrees)
  double semi_major = 0, semi_minor = 0;  ///< the CRS's ellipsoid, metres (0: unknown)
  bool has_nodata = false;
  double nodata = 0;
  double scale = 1, offset = 0;
  int block_width = 0, block_height = 0;  ///< of band 1
  /// Files the dataset reads beside its own (a VRT's sources) that are
  /// missing or unreadable: the first such, empty when none.
  std::string missing_file;
};

/// A raster open for reading (opaque; made and freed by the module).
struct GdalReader;

/// The module's functions: failure is false or null with `*why` set to
/// GDAL's message; none throws.
struct GdalApi {
  unsigned long long abi;  ///< kGdalAbi of the module's build
  /// Opens `path` as a raster; fills `*info`. Null (and `*why`) when GDAL
  /// cannot open it as one; then `info->driver` names the driver that
  /// claims the file (a damaged file of a format GDAL knows), or is empty.
  GdalReader* (*open)(const char* path, GdalRasterInfo* info, std::string* why);
  /// Reads pixels [x0, x0 + w) x [y0, y0 + h), bands 1..info.bands, as
  /// info.type, channel-interleaved, row r at out + r * row_bytes. Not
  /// thread-safe for one reader.
  bool (*read)(GdalReader* r, int x0, int y0, int w, int h, void* out, std::size_t row_bytes,
               std::string* why);
  void (*close)(GdalReader* r);
};

/// The module's functions, loaded on first use (thread-safe). Throws
/// std::runtime_error naming every place tried when no usable module is
/// found.
const GdalApi& Gdal();

}  // namespace planet::detail
