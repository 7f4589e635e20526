#include "geotiff.h"

#include <geotiff/geo_normalize.h>
#include <geotiff/geotiff.h>
#include <geotiff/geovalues.h>
#include <geotiff/xtiffio.h>
#include <sys/stat.h>
#include <tiffio.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>

namespace planet::detail {
namespace {

std::string Quote(const std::string& path) { return "'" + path + "'"; }

struct TiffCloser {
  void operator()(TIFF* t) const { XTIFFClose(t); }
};
struct GtifCloser {
  void operator()(GTIF* g) const { GTIFFree(g); }
};


std::optional<unsigned short> ShortKey(GTIF* g, geokey_t key) {
  unsigned short v = 0;
  if (GTIFKeyGetSHORT(g, key, &v, 0, 1) == 1) return v;
  return std::nullopt;
}

std::optional<double> DoubleKey(GTIF* g, geokey_t key) {
  double v = 0;
  if (GTIFKeyGetDOUBLE(g, key, &v, 0, 1) == 1) return v;
  return std::nullopt;
}

// The value of <Item name="NAME" ...>VALUE</Item> in GDAL's metadata XML.
std::optional<double> GdalMetadataItem(const std::string& xml, const std::string& name) {
  const std::string open = "name=\"" + name + "\"";
  const std::size_t at = xml.find(open);
  if (at == std::string::npos) return std::nullopt;
  const std::size_t gt = xml.find('>', at);
  const std::size_t lt = xml.find('<', gt);
  if (gt == std::string::npos || lt == std::string::npos) return std::nullopt;
  const std::string text = xml.substr(gt + 1, lt - gt - 1);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// Known geographic CRSs by EPSG code: name and ellipsoid.
struct KnownCrs {
  int code;
  double a, inv_f;
};
constexpr KnownCrs kKnownGeographic[] = {
    {4326, 6378137.0, 298.257223563},   // WGS 84
    {4269, 6378137.0, 298.257222101},   // NAD83 (GRS 1980)
    {4258, 6378137.0, 298.257222101},   // ETRS89 (GRS 1980)
    {4322, 6378135.0, 298.26},          // WGS 72
    {4230, 6378388.0, 297.0},           // ED50 (International 1924)
    {4267, 6378206.4, 294.978698214},   // NAD27 (Clarke 1866)
    {4047, 6371007.0, 0.0},             // sphere (GRS 1980 authalic)
};

void CheckStripsInsideFile(TIFF* tif, const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return;
  const auto file_size = static_cast<std::uint64_t>(st.st_size);
  const bool tiled = TIFFIsTiled(tif);
  const std::uint32_t count = tiled ? TIFFNumberOfTiles(tif) : TIFFNumberOfStrips(tif);
  std::uint64_t* offsets = nullptr;
  std::uint64_t* sizes = nullptr;
  const ttag_t off_tag = tiled ? TIFFTAG_TILEOFFSETS : TIFFTAG_STRIPOFFSETS;
  const ttag_t size_tag = tiled ? TIFFTAG_TILEBYTECOUNTS : TIFFTAG_STRIPBYTECOUNTS;
  if (!TIFFGetField(tif, off_tag, &offsets) || !TIFFGetField(tif, size_tag, &sizes)) {
    throw InputError(Quote(path) + ": corrupt TIFF: no " + (tiled ? "tile" : "strip") +
                     " offsets");
  }
  for (std::uint32_t i = 0; i < count; ++i) {
    if (offsets[i] + sizes[i] > file_size) {
      throw InputError(Quote(path) + ": truncated file: " + (tiled ? "tile " : "strip ") +
                       std::to_string(i) + " ends at byte " +
                       std::to_string(offsets[i] + sizes[i]) + " but the file has " +
                       std::to_string(file_size) + " bytes");
    }
  }
}

// TIFF field types (TIFF 6.0 section 2; BigTIFF adds 16..18).
const char* TiffTypeName(unsigned type) {
  static constexpr std::array<const char*, 19> kNames = {
      "type 0", "BYTE",  "ASCII",  "SHORT",     "LONG",  "RATIONAL", "SBYTE",
      "UNDEFINED", "SSHORT", "SLONG", "SRATIONAL", "FLOAT", "DOUBLE", "IFD",
      "type 14", "type 15", "LONG8", "SLONG8", "IFD8"};
  return type < kNames.size() ? kNames[type] : "an unknown type";
}

// The tags libplanet relies on and the types the specifications allow for
// them (bit t set: type t allowed).
struct ExpectedTag {
  std::uint16_t tag;
  const char* name;
  std::uint32_t types;
  const char* allowed;
};
constexpr std::uint32_t Bit(unsigned type) { return 1u << type; }
constexpr ExpectedTag kExpectedTags[] = {
    {256, "ImageWidth", Bit(3) | Bit(4) | Bit(16), "SHORT or LONG"},
    {257, "ImageLength", Bit(3) | Bit(4) | Bit(16), "SHORT or LONG"},
    {258, "BitsPerSample", Bit(3), "SHORT"},
    {277, "SamplesPerPixel", Bit(3), "SHORT"},
    {339, "SampleFormat", Bit(3), "SHORT"},
    {33550, "ModelPixelScale", Bit(12), "DOUBLE"},
    {33922, "ModelTiepoint", Bit(12), "DOUBLE"},
    {34264, "ModelTransformation", Bit(12), "DOUBLE"},
    {34735, "GeoKeyDirectory", Bit(3), "SHORT"},
    {34736, "GeoDoubleParams", Bit(12), "DOUBLE"},
    {34737, "GeoAsciiParams", Bit(2), "ASCII"},
    {42112, "GDAL_METADATA", Bit(2), "ASCII"},
    {42113, "GDAL_NODATA", Bit(2), "ASCII"},
};

}  // namespace

void SilenceLibtiff() {
  static const bool once = [] {
    TIFFSetWarningHandler(nullptr);
    TIFFSetErrorHandler(nullptr);
    return true;
  }();
  (void)once;
}

TiffDirectoryScan ScanTiffDirectory(const std::string& path) {
  TiffDirectoryScan scan;
  std::ifstream in(path, std::ios::binary);
  unsigned char header[16] = {};
  if (!in.read(reinterpret_cast<char*>(header), 8)) return scan;
  const bool little = header[0] == 'I' && header[1] == 'I';
  if (!little && !(header[0] == 'M' && header[1] == 'M')) return scan;
  // Unsigned integer of n bytes at p in the file's byte order.
  auto get = [little](const unsigned char* p, int n) {
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= std::uint64_t{p[little ? i : n - 1 - i]} << (8 * i);
    return v;
  };
  const std::uint64_t version = get(header + 2, 2);
  const bool big = version == 43;
  if (version != 42 && !big) return scan;
  if (big && !in.read(reinterpret_cast<char*>(header + 8), 8)) return scan;
  const std::uint64_t ifd = big ? get(header + 8, 8) : get(header + 4, 4);
  const int count_size = big ? 8 : 2, entry_size = big ? 20 : 12, value_size = big ? 8 : 4;
  unsigned char count_bytes[8] = {};
  in.seekg(static_cast<std::streamoff>(std::min<std::uint64_t>(ifd, 1ull << 62)));
  if (!in || !in.read(reinterpret_cast<char*>(count_bytes), count_size)) return scan;
  const std::uint64_t count = get(count_bytes, count_size);
  if (count == 0 || count > 4096) return scan;  // libtiff refuses such a directory itself
  std::vector<unsigned char> entries(count * entry_size);
  if (!in.read(reinterpret_cast<char*>(entries.data()), static_cast<std::streamsize>(entries.size()))) {
    return scan;
  }
  scan.read = true;
  for (std::uint64_t k = 0; k < count; ++k) {
    const unsigned char* e = entries.data() + k * entry_size;
    const auto tag = static_cast<std::uint16_t>(get(e, 2));
    const auto type = static_cast<unsigned>(get(e + 2, 2));
    for (const ExpectedTag& x : kExpectedTags) {
      if (x.tag != tag) continue;
      if (type >= 32 || !(x.types & Bit(type))) {
        throw InputError(Quote(path) + ": TIFF tag " + x.name + " (" + std::to_string(tag) +
                         ") has type " + TiffTypeName(type) + "; the specification requires " +
                         x.allowed);
      }
    }
    if (tag == 256 || tag == 257) {
      const int n = type == 3 ? 2 : type == 4 ? 4 : 8;
      const std::uint64_t v = n <= value_size ? get(e + 4 + value_size, n) : 0;
      (tag == 256 ? scan.width : scan.height) = v;
    }
  }
  return scan;
}

GeoTiffInfo ReadGeoTiff(const std::string& path, int width, int height) {
  SilenceLibtiff();
  std::unique_ptr<TIFF, TiffCloser> tif(XTIFFOpen(path.c_str(), "r"));
  if (!tif) throw InputError(Quote(path) + ": libtiff cannot open it as a TIFF file");
  CheckStripsInsideFile(tif.get(), path);

  GeoTiffInfo info;
  // libtiff registers GDAL's two ASCII tags with a passed count.
  std::uint32_t text_count = 0;
  if (char* nodata = nullptr;
      TIFFGetField(tif.get(), TIFFTAG_GDAL_NODATA, &text_count, &nodata) && nodata) {
    char* end = nullptr;
    const double v = std::strtod(nodata, &end);
    if (end != nodata) info.nodata = v;  // "nan" parses too: NaN pixels are nodata anyway
  }
  if (char* xml = nullptr;
      TIFFGetField(tif.get(), TIFFTAG_GDAL_METADATA, &text_count, &xml) && xml) {
    if (auto s = GdalMetadataItem(xml, "SCALE")) info.scale = *s;
    if (auto o = GdalMetadataItem(xml, "OFFSET")) info.offset = *o;
  }

  std::uint16_t count = 0;
  double* scale = nullptr;
  double* tie = nullptr;
  double* matrix = nullptr;
  std::uint16_t tie_count = 0, matrix_count = 0;
  const bool has_scale = TIFFGetField(tif.get(), TIFFTAG_GEOPIXELSCALE, &count, &scale) && count >= 2;
  const bool has_tie = TIFFGetField(tif.get(), TIFFTAG_GEOTIEPOINTS, &tie_count, &tie) && tie_count >= 6;
  const bool has_matrix =
      TIFFGetField(tif.get(), TIFFTAG_GEOTRANSMATRIX, &matrix_count, &matrix) && matrix_count >= 16;
  if (!has_matrix && !(has_scale && has_tie)) return info;  // not georeferenced

  std::unique_ptr<GTIF, GtifCloser> gtif(GTIFNew(tif.get()));
  if (!gtif) throw InputError(Quote(path) + ": corrupt GeoTIFF keys");
  const auto model = ShortKey(gtif.get(), GTModelTypeGeoKey);
  if (model && *model == ModelTypeProjected) {
    const auto pcs = ShortKey(gtif.get(), ProjectedCSTypeGeoKey);
    const std::string name = pcs && *pcs != KvUserDefined ? "EPSG:" + std::to_string(*pcs)
                                                          : std::string("a user-defined projection");
    throw InputError(Quote(path) + ": projected CRS " + name +
                     " is not supported: libplanet reads latitude/longitude (geographic) "
                     "rasters; reproject it to EPSG:4326 first (e.g. gdalwarp -t_srs EPSG:4326)");
  }
  if (model && *model == ModelTypeGeocentric) {
    throw InputError(Quote(path) + ": geocentric model type is not supported: libplanet reads "
                     "latitude/longitude (geographic) rasters");
  }

  GeoReference& g = info.geo;
  const auto geog = ShortKey(gtif.get(), GeographicTypeGeoKey);
  if (geog && *geog != KvUserDefined) {
    g.crs = "EPSG:" + std::to_string(*geog);
    for (const KnownCrs& k : kKnownGeographic) {
      if (k.code == *geog) {
        g.crs_semi_major = k.a;
        g.crs_semi_minor = k.inv_f > 0 ? k.a * (1 - 1 / k.inv_f) : k.a;
      }
    }
  } else {
    g.crs = "user-defined geographic";
    const auto a = DoubleKey(gtif.get(), GeogSemiMajorAxisGeoKey);
    const auto b = DoubleKey(gtif.get(), GeogSemiMinorAxisGeoKey);
    const auto inv_f = DoubleKey(gtif.get(), GeogInvFlatteningGeoKey);
    if (a) {
      g.crs_semi_major = *a;
      g.crs_semi_minor = b ? *b : (inv_f && *inv_f > 0 ? *a * (1 - 1 / *inv_f) : *a);
    }
  }
  const auto raster_type = ShortKey(gtif.get(), GTRasterTypeGeoKey);
  g.pixel_is_point = raster_type && *raster_type == RasterPixelIsPoint;

  // Model coordinates of raster point (i, j): x = x0 + i dx, y = y0 - j dy.
  double x0 = 0, y0 = 0, dx = 0, dy = 0;
  if (has_matrix) {
    // Row-major 4x4: x = m0 i + m1 j + m3, y = m4 i + m5 j + m7.
    if (matrix[1] != 0 || matrix[4] != 0) {
      throw InputError(Quote(path) + ": rotated or sheared ModelTransformation (terms " +
                       std::to_string(matrix[1]) + ", " + std::to_string(matrix[4]) +
                       ") is not supported: libplanet reads north-up latitude/longitude grids");
    }
    dx = matrix[0];
    dy = -matrix[5];
    x0 = matrix[3];
    y0 = matrix[7];
  } else {
    dx = scale[0];
    dy = scale[1];
    x0 = tie[3] - tie[0] * dx;
    y0 = tie[4] + tie[1] * dy;
  }
  if (!(std::isfinite(dx) && std::isfinite(dy) && std::isfinite(x0) && std::isfinite(y0)) ||
      !(dx > 0) || !(dy > 0)) {
    throw InputError(Quote(path) + ": unusable pixel size (" + std::to_string(dx) + ", " +
                     std::to_string(dy) +
                     " degrees): libplanet needs positive steps, west to east and north to south");
  }
  // PixelIsPoint: the model coordinates name pixel centres; move them to
  // the pixel's north-west corner.
  if (g.pixel_is_point) {
    x0 -= 0.5 * dx;
    y0 += 0.5 * dy;
  }
  g.west = x0;
  g.north = y0;
  g.lon_step = dx;
  g.lat_step = dy;
  const double south = y0 - height * dy;
  if (y0 > 90 + dy || south < -90 - dy || width * dx > 360 + 2 * dx) {
    throw InputError(Quote(path) + ": georeferencing covers latitudes " + std::to_string(south) +
                     " to " + std::to_string(y0) + " and " + std::to_string(width * dx) +
                     " degrees of longitude: not a latitude/longitude grid");
  }
  info.georeferenced = true;
  return info;
}

}  // namespace planet::detail
