// Vertical datums: the geoid grid and the direction of conversions.
#include "planet/vertical.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace planet {

const char* VerticalDatumName(VerticalDatum datum) {
  switch (datum) {
    case VerticalDatum::kEllipsoid: return "ellipsoid";
    case VerticalDatum::kGeoid: return "geoid";
    default: return "unspecified";
  }
}

std::optional<VerticalDatum> ParseVerticalDatum(std::string_view name) {
  if (name == "ellipsoid") return VerticalDatum::kEllipsoid;
  if (name == "geoid") return VerticalDatum::kGeoid;
  if (name == "unspecified") return VerticalDatum::kUnspecified;
  return std::nullopt;
}

int VerticalShiftSign(VerticalDatum from, VerticalDatum to) {
  if (from == VerticalDatum::kUnspecified || to == VerticalDatum::kUnspecified || from == to) {
    return 0;
  }
  return from == VerticalDatum::kGeoid ? 1 : -1;  // h = H + N
}

GeoidGrid::~GeoidGrid() = default;

std::unique_ptr<GeoidGrid> GeoidGrid::Open(const std::string& path, std::size_t cache_bytes) {
  RasterOpenOptions ro;
  ro.cache_bytes = cache_bytes;
  ro.imagery = false;
  std::unique_ptr<RasterSource> source;
  try {
    source = RasterSource::Open(path, ro);
  } catch (const InputError& e) {
    throw InputError(std::string("geoid grid: ") + e.what());
  }
  const RasterSpec& s = source->spec();
  if (s.channels != 1) {
    throw InputError("geoid grid '" + path + "' has " + std::to_string(s.channels) +
                     " channels; a grid of undulations has one");
  }
  const GeoReference& g = s.geo;
  const double south = g.north - s.height * g.lat_step;
  if (g.PeriodColumns(s.width) == 0 || g.north < 90 - g.lat_step || south > -90 + g.lat_step) {
    char box[128];
    std::snprintf(box, sizeof box, "%.6g,%.6g,%.6g,%.6g", g.west, south,
                  g.west + s.width * g.lon_step, g.north);
    throw InputError("geoid grid '" + path + "' is not global (it covers " + box +
                     "; a geoid grid must span 360 degrees of longitude and reach both poles)");
  }
  return std::unique_ptr<GeoidGrid>(new GeoidGrid(std::move(source)));
}

double GeoidGrid::Undulation(double lat, double lon) const {
  const RasterSpec& s = source_->spec();
  const GeoReference& g = s.geo;
  const int period = g.PeriodColumns(s.width);
  // Continuous pixel coordinates of the place, pixel centres at k + 0.5.
  const double x = (lon - g.west) / g.lon_step - 0.5;
  const double y = std::clamp((g.north - lat) / g.lat_step - 0.5, 0.0, s.height - 1.0);
  const double x0 = std::floor(x), y0 = std::min(std::floor(y), s.height - 2.0);
  const double fx = x - x0, fy = y - y0;
  double sum = 0, weight = 0;
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      long col = static_cast<long>(x0) + dx;
      col = ((col % period) + period) % period;
      const int row = static_cast<int>(y0) + dy;
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      if (w == 0) continue;
      const std::vector<float> v = source_->PixelValues(static_cast<int>(col), row);
      if (v.empty() || !(v[0] == v[0])) continue;
      sum += w * v[0];
      weight += w;
    }
  }
  return weight > 0 ? sum / weight : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace planet
