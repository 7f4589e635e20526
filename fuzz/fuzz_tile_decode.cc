// Tile decoding: DecodeTile (store.h) on the fuzzer's bytes. The first byte
// picks the tile format (data type, encoding, border), the second the tile
// size; the rest is the tile. Only InputError may come out, and a decoded
// tile has exactly the format's samples, with int16 and rgba8 values in
// their ranges.
#include <cmath>
#include <cstdint>

#include "fuzz_util.h"
#include "planet/raster.h"
#include "planet/store.h"

using planet::fuzz::Fail;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  using planet::TileDataType;
  using planet::TileEncoding;
  static constexpr std::pair<TileDataType, TileEncoding> kFormats[] = {
      {TileDataType::kRgba8, TileEncoding::kPng},    {TileDataType::kInt16, TileEncoding::kPng},
      {TileDataType::kFloat32, TileEncoding::kRaw},  {TileDataType::kFloat32, TileEncoding::kDeflate},
      {TileDataType::kFloat32, TileEncoding::kZstd},
  };
  planet::TileFormat f;
  f.type = kFormats[data[0] % 5].first;
  f.encoding = kFormats[data[0] % 5].second;
  f.layout = {1 + data[1] % 64, 1 + (data[0] / 5) % 4};
  f.scale = 0.5;
  f.offset = -10;
  try {
    const planet::TileImage img = planet::DecodeTile(f, {data + 2, size - 2}, "tile");
    if (img.size != f.stored_size() || img.channels != f.channels() ||
        img.values.size() != f.sample_count()) {
      Fail("decoded tile has the wrong shape");
    }
    for (float v : img.values) {
      if (f.type == TileDataType::kRgba8 && !(v >= 0 && v <= 255)) Fail("rgba8 value out of range");
      if (f.type == TileDataType::kInt16 && !std::isnan(v) &&
          !(v >= -32767 * 0.5 - 10 && v <= 32767 * 0.5 - 10)) {
        Fail("int16 value out of range");
      }
    }
  } catch (const planet::InputError&) {
    // not a tile of that format: the documented outcome
  }
  return 0;
}
