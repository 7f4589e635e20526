// Writes small GeoTIFFs with exactly the tags a test needs (libtiff +
// libgeotiff), so that every georeferencing case can be tested.
#pragma once

#include <geotiff/geotiff.h>
#include <geotiff/geovalues.h>
#include <geotiff/xtiffio.h>
#include <tiffio.h>

#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace planet::testing {

struct TestTiff {
  int width = 8, height = 4, channels = 1;
  int bits = 32;                  ///< 8, 16, 32, 64
  int sample_format = SAMPLEFORMAT_IEEEFP;  ///< SAMPLEFORMAT_UINT / INT / IEEEFP
  std::vector<double> values;     ///< width * height * channels, row-major, interleaved
  // Georeferencing (only written when `georeferenced`).
  bool georeferenced = true;
  int model = ModelTypeGeographic;
  int geographic_code = 4326;     ///< GeographicTypeGeoKey (KvUserDefined: none)
  int projected_code = 0;         ///< ProjectedCSTypeGeoKey when model is projected
  bool pixel_is_point = false;
  double west = -180, north = 90, lon_step = 45, lat_step = 45;  ///< tiepoint + scale
  std::optional<std::vector<double>> transformation;  ///< 16 values instead of tie + scale
  std::optional<std::string> nodata;                  ///< GDAL_NODATA text
  std::optional<std::string> gdal_metadata;           ///< GDAL_METADATA XML
  int tile = 0;                   ///< tile side (0: strips)
  int tile_height = 0;            ///< tile height where it differs from `tile`
  int rows_per_strip = 1;
  int compression = COMPRESSION_NONE;
  int predictor = PREDICTOR_NONE; ///< with deflate, LZW or zstd
  const char* mode = "w";         ///< libtiff's open mode: "wb" big-endian, "w8" BigTIFF
};

/// An 8-bit RGB raster of w x h pixels from (west, north) at `step` degrees
/// a pixel, every sample `value` (replace `values` for a pattern).
inline TestTiff RgbTestTiff(int w, int h, double west, double north, double step,
                            double value = 100) {
  TestTiff t;
  t.width = w;
  t.height = h;
  t.channels = 3;
  t.bits = 8;
  t.sample_format = SAMPLEFORMAT_UINT;
  t.west = west;
  t.north = north;
  t.lon_step = t.lat_step = step;
  t.values.assign(static_cast<std::size_t>(w) * h * 3, value);
  return t;
}

inline void WriteTestTiff(const std::string& path, const TestTiff& t) {
  TIFF* tif = XTIFFOpen(path.c_str(), t.mode);
  if (!tif) throw std::runtime_error("cannot write " + path);
  TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, t.width);
  TIFFSetField(tif, TIFFTAG_IMAGELENGTH, t.height);
  TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, t.channels);
  TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, t.bits);
  TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, t.sample_format);
  TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, t.channels >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
  if (t.channels == 2 || t.channels == 4) {
    const std::uint16_t extra = EXTRASAMPLE_UNASSALPHA;
    TIFFSetField(tif, TIFFTAG_EXTRASAMPLES, 1, &extra);
  }
  if (t.compression != COMPRESSION_NONE) TIFFSetField(tif, TIFFTAG_COMPRESSION, t.compression);
  if (t.predictor != PREDICTOR_NONE) TIFFSetField(tif, TIFFTAG_PREDICTOR, t.predictor);
  const int tile_w = t.tile, tile_h = t.tile_height > 0 ? t.tile_height : t.tile;
  if (t.tile > 0) {
    TIFFSetField(tif, TIFFTAG_TILEWIDTH, tile_w);
    TIFFSetField(tif, TIFFTAG_TILELENGTH, tile_h);
  } else {
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, t.rows_per_strip);
  }
  // libtiff does not know GDAL's two ASCII tags: register them as a reader
  // sees unknown tags (variable count, passed with the value, NUL included).
  static const TIFFFieldInfo kGdalFields[] = {
      {TIFFTAG_GDAL_METADATA, TIFF_VARIABLE2, TIFF_VARIABLE2, TIFF_ASCII, FIELD_CUSTOM, 1, 1,
       const_cast<char*>("GDALMetadata")},
      {TIFFTAG_GDAL_NODATA, TIFF_VARIABLE2, TIFF_VARIABLE2, TIFF_ASCII, FIELD_CUSTOM, 1, 1,
       const_cast<char*>("GDALNoDataValue")},
  };
  TIFFMergeFieldInfo(tif, kGdalFields, 2);
  if (t.nodata) {
    TIFFSetField(tif, TIFFTAG_GDAL_NODATA, static_cast<std::uint32_t>(t.nodata->size() + 1),
                 t.nodata->c_str());
  }
  if (t.gdal_metadata) {
    TIFFSetField(tif, TIFFTAG_GDAL_METADATA,
                 static_cast<std::uint32_t>(t.gdal_metadata->size() + 1), t.gdal_metadata->c_str());
  }
  if (t.georeferenced) {
    if (t.transformation) {
      TIFFSetField(tif, TIFFTAG_GEOTRANSMATRIX, 16, t.transformation->data());
    } else {
      const double scale[3] = {t.lon_step, t.lat_step, 0};
      const double tie[6] = {0, 0, 0, t.west, t.north, 0};
      TIFFSetField(tif, TIFFTAG_GEOPIXELSCALE, 3, scale);
      TIFFSetField(tif, TIFFTAG_GEOTIEPOINTS, 6, tie);
    }
    GTIF* g = GTIFNew(tif);
    GTIFKeySet(g, GTModelTypeGeoKey, TYPE_SHORT, 1, t.model);
    GTIFKeySet(g, GTRasterTypeGeoKey, TYPE_SHORT, 1,
               t.pixel_is_point ? RasterPixelIsPoint : RasterPixelIsArea);
    if (t.model == ModelTypeProjected) {
      GTIFKeySet(g, ProjectedCSTypeGeoKey, TYPE_SHORT, 1, t.projected_code);
    } else {
      GTIFKeySet(g, GeographicTypeGeoKey, TYPE_SHORT, 1, t.geographic_code);
    }
    GTIFWriteKeys(g);
    GTIFFree(g);
  }
  const int bytes = t.bits / 8;
  auto put = [&](unsigned char* dst, double v) {
    if (t.sample_format == SAMPLEFORMAT_IEEEFP && bytes == 4) {
      const float f = static_cast<float>(v);
      std::memcpy(dst, &f, 4);
    } else if (t.sample_format == SAMPLEFORMAT_IEEEFP) {
      std::memcpy(dst, &v, 8);
    } else if (bytes == 1) {
      *dst = static_cast<std::uint8_t>(v);
    } else if (t.sample_format == SAMPLEFORMAT_INT && bytes == 2) {
      const auto s = static_cast<std::int16_t>(v);
      std::memcpy(dst, &s, 2);
    } else if (bytes == 2) {
      const auto s = static_cast<std::uint16_t>(v);
      std::memcpy(dst, &s, 2);
    } else {
      const auto s = static_cast<std::int32_t>(v);
      std::memcpy(dst, &s, 4);
    }
  };
  const std::size_t pixel = static_cast<std::size_t>(bytes) * t.channels;
  if (t.tile > 0) {
    std::vector<unsigned char> buf(pixel * tile_w * tile_h);
    for (int ty = 0; ty < t.height; ty += tile_h) {
      for (int tx = 0; tx < t.width; tx += tile_w) {
        std::fill(buf.begin(), buf.end(), 0);
        for (int y = ty; y < std::min(t.height, ty + tile_h); ++y) {
          for (int x = tx; x < std::min(t.width, tx + tile_w); ++x) {
            for (int c = 0; c < t.channels; ++c) {
              put(buf.data() + ((y - ty) * tile_w + (x - tx)) * pixel + c * bytes,
                  t.values[(static_cast<std::size_t>(y) * t.width + x) * t.channels + c]);
            }
          }
        }
        TIFFWriteTile(tif, buf.data(), tx, ty, 0, 0);
      }
    }
  } else {
    std::vector<unsigned char> row(pixel * t.width);
    for (int y = 0; y < t.height; ++y) {
      for (int x = 0; x < t.width * t.channels; ++x) {
        put(row.data() + x * bytes, t.values[static_cast<std::size_t>(y) * t.width * t.channels + x]);
      }
      TIFFWriteScanline(tif, row.data(), y, 0);
    }
  }
  XTIFFClose(tif);
}

}  // namespace planet::testing
