// libplanet: vertical datums of elevation data.
//
// Heights come on different vertical datums. Ellipsoidal heights h are
// measured along the normal from the body's reference ellipsoid;
// orthometric heights H (what most DEMs, SRTM and ETOPO included, give) are
// measured from a geoid, an equipotential surface that lies N metres above
// the ellipsoid (N, the geoid undulation, is positive where the geoid is
// above the ellipsoid: about +85 m near New Guinea, about -106 m south of
// India for EGM96). The two are related by
//
//     h = H + N.
//
// A GeoidGrid is a global raster of N in metres on a regular lat/lon grid
// (such as EGM96's 15' grid, data/egm96_15.tif, which proj-data installs
// too), read through RasterSource and sampled bilinearly.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "planet/raster.h"

namespace planet {

/// The vertical datum of elevation values.
enum class VerticalDatum : std::uint8_t {
  kUnspecified,  ///< not declared: taken to be the datum of the output (no conversion)
  kEllipsoid,    ///< heights h above the body's reference ellipsoid, metres
  kGeoid,        ///< orthometric heights H above a geoid, metres
};

/// "unspecified", "ellipsoid", "geoid".
const char* VerticalDatumName(VerticalDatum datum);
/// The datum called `name` (one of VerticalDatumName's), if any.
std::optional<VerticalDatum> ParseVerticalDatum(std::string_view name);

/// A global grid of geoid undulations N (metres, positive where the geoid
/// lies above the ellipsoid). Thread-safe.
class GeoidGrid {
 public:
  /// Opens the raster at `path` (one channel, elevation, georeferenced).
  /// Throws InputError naming the file when it cannot be read, has more
  /// than one channel, or is not global (its columns must span exactly 360
  /// degrees of longitude, wrapping, and its rows reach both poles to within
  /// one pixel).
  static std::unique_ptr<GeoidGrid> Open(const std::string& path,
                                         std::size_t cache_bytes = std::size_t(64) << 20);
  ~GeoidGrid();

  /// The undulation N in metres at geodetic (lat, lon) degrees: bilinear
  /// between the four grid pixel centres around the place (longitudes wrap;
  /// rows are clamped at the poles). NaN where the grid has no data there.
  double Undulation(double lat, double lon) const;

  /// The raster holding the grid (for resampling it onto tiles).
  const RasterSource& source() const { return *source_; }
  /// The path it was opened from.
  const std::string& path() const { return source_->spec().path; }

 private:
  explicit GeoidGrid(std::unique_ptr<RasterSource> source) : source_(std::move(source)) {}
  std::unique_ptr<RasterSource> source_;
};

/// The value to add to heights on datum `from` to put them on datum `to`,
/// per metre of undulation N: +1 from geoid to ellipsoid (h = H + N), -1
/// from ellipsoid to geoid, 0 when they are the same or either is
/// unspecified.
int VerticalShiftSign(VerticalDatum from, VerticalDatum to);

}  // namespace planet
