// GeoTIFF georeferencing and metadata: RasterSource::Open (raster.h) on the
// fuzzer's bytes as a .tif file, i.e. the TIFF directory scan, libgeotiff's
// keys, GDAL's nodata and metadata tags, the size and type checks; then
// pixels of small rasters through the block cache and decoder.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "fuzz_util.h"
#include "planet/raster.h"

using planet::fuzz::Fail;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = planet::fuzz::WriteScratchFile("input.tif", data, size);
  planet::RasterOpenOptions options;
  options.cache_bytes = std::size_t(4) << 20;
  options.warn = [](const std::string&) {};
  try {
    const auto raster = planet::RasterSource::Open(path, options);
    const planet::RasterSpec& s = raster->spec();
    if (s.width < 1 || s.height < 1 || s.channels < 1 || s.channels > 4) {
      Fail("Open accepted " + std::to_string(s.width) + " x " + std::to_string(s.height) + " x " +
           std::to_string(s.channels));
    }
    const planet::GeoReference& g = s.geo;
    if (!(g.lon_step > 0) || !(g.lat_step > 0) || !std::isfinite(g.west) ||
        !std::isfinite(g.north) || !std::isfinite(g.lon_step) || !std::isfinite(g.lat_step)) {
      Fail("Open accepted an unusable georeference");
    }
    // Pixels are decoded by libtiff (directly where blocks can hold the
    // file's layout as it is, else through OpenImageIO); a striped file is
    // read a band of block_size() rows at a time, so read them only where
    // that band is small. And only for one input in four (chosen by its
    // last byte): OpenImageIO 2.4's read_scanlines allocates 64 MiB per
    // call, which makes a read three times the cost of an Open.
    const std::uint64_t band = static_cast<std::uint64_t>(s.width) *
                               std::min(s.height, raster->block_size()) * s.channels * 8;
    if (band <= (std::uint64_t{16} << 20) && data[size - 1] % 4 == 0) {
      const int xs[] = {0, s.width / 2, s.width - 1}, ys[] = {0, s.height / 2, s.height - 1};
      for (int y : ys) {
        for (int x : xs) {
          const std::vector<float> v = raster->PixelValues(x, y);
          if (static_cast<int>(v.size()) != s.channels) Fail("PixelValues: wrong channel count");
        }
      }
    }
  } catch (const planet::InputError&) {
    // A refused file: the documented outcome.
  }
  return 0;
}
