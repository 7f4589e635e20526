// libplanet, private: one block of a raster's pixels as the cache holds it
// (RasterBlock) and the decoding of its pixels into values (PixelDecoder),
// inline for the resampler's sampling loops (resample.cc). Kept out of the
// public raster.h: compiler-specific code stays in the library.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "planet/raster.h"

// Forced inlining where the compiler supports it: measured in the sampling
// loops (a call per pixel costs more than the decode).
#if defined(__GNUC__)
#define PLANET_ALWAYS_INLINE [[gnu::always_inline]] inline
#else
#define PLANET_ALWAYS_INLINE inline
#endif

namespace planet {

/// One block of a raster's pixels as stored in the cache: the file's own
/// samples (float64 is narrowed to float32 on read), channel-interleaved,
/// `width` x `height` pixels from (x0, y0). RasterSource::Decode turns a
/// pixel into values; keeping the file's type keeps 8-bit imagery at a
/// quarter of the memory float would take. The samples are in memory that
/// `owner` keeps valid: a slot of the source's block memory (decoded
/// files), or the file's bytes in place (an uncompressed TIFF, mapped);
/// or in `data`, for blocks made by hand.
struct RasterBlock {
  int x0 = 0, y0 = 0, width = 0, height = 0, channels = 0;
  SampleType type = SampleType::kUInt8;  ///< never kFloat64
  std::vector<unsigned char> data;       ///< the samples when the block holds a copy
  const unsigned char* pixels = nullptr;  ///< the bytes of pixel (x0, y0)
  std::size_t stride = 0;                ///< bytes from one row of the block to the next
  std::shared_ptr<const void> owner;     ///< what keeps `pixels` valid when not `data`
  std::size_t sample_size() const { return type == SampleType::kUInt8 ? 1 : type == SampleType::kFloat32 ? 4 : 2; }
  /// Bytes of samples the block holds (what the cache budget counts).
  std::size_t bytes() const {
    return static_cast<std::size_t>(width) * height * channels * sample_size();
  }
  /// The bytes of pixel (x, y), in raster pixel coordinates.
  const unsigned char* PixelBytes(int x, int y) const {
    return pixels + static_cast<std::size_t>(y - y0) * stride +
           static_cast<std::size_t>(x - x0) * channels * sample_size();
  }
};

/// Turns stored pixels into values (see RasterSource::Decode). A small value
/// type, valid while its RasterSource lives; inline for the sampling loops.
struct PixelDecoder {
  const float* lut = nullptr;        ///< 8/16-bit: raw code -> value (NaN: no data)
  const float* alpha_lut = nullptr;  ///< 8/16-bit: raw code -> alpha value
  int channels = 1;
  bool alpha = false;
  bool multi_nodata = false;         ///< multi-channel nodata: all channels must match
  bool float_nodata = false;         ///< float32 file with a nodata value
  double nodata = 0;
  float nodata_f = 0;
  float scale = 1, offset = 0;
  /// 8/16-bit samples whose lut never gives NaN and no multi-channel nodata:
  /// every pixel is valid and decodes by table alone.
  bool lut_always_valid = false;

  /// Decodes pixel (x, y) of `block` into out[0..channels); false for no data.
  bool Decode(const RasterBlock& block, int x, int y, float* out) const {
    switch (channels) {
      case 1: return DecodeN<1>(block, x, y, out);
      case 2: return DecodeN<2>(block, x, y, out);
      case 3: return DecodeN<3>(block, x, y, out);
      default: return DecodeN<4>(block, x, y, out);
    }
  }

  /// The values of pixel (x, y) as Decode gives them but with colour not
  /// premultiplied by alpha (what a float32 copy of the pixel holds).
  bool Values(const RasterBlock& block, int x, int y, float* out) const {
    switch (channels) {
      case 1: return DecodeN<1, false>(block, x, y, out);
      case 2: return DecodeN<2, false>(block, x, y, out);
      case 3: return DecodeN<3, false>(block, x, y, out);
      default: return DecodeN<4, false>(block, x, y, out);
    }
  }

  /// Decode for a raster of NC channels (NC == channels); kPremultiply:
  /// colour times alpha (Decode), else as stored (Values).
  template <int NC, bool kPremultiply = true>
  PLANET_ALWAYS_INLINE bool DecodeN(const RasterBlock& block, int x, int y,
                                             float* out) const {
    const unsigned char* p = block.PixelBytes(x, y);
    constexpr int nc = NC;
    bool valid = true;
    switch (block.type) {
      case SampleType::kUInt8: {
        // Colour channels through lut (NaN for a one-channel nodata code).
        for (int c = 0; c < nc; ++c) out[c] = lut[p[c]];
        if (alpha) out[nc - 1] = alpha_lut[p[nc - 1]];
        if (multi_nodata) {
          bool all = true;
          for (int c = 0; c < nc; ++c) all = all && p[c] == nodata;
          valid = !all;
        }
        break;
      }
      case SampleType::kUInt16:
      case SampleType::kInt16: {
        bool all = multi_nodata;
        for (int c = 0; c < nc; ++c) {
          std::uint16_t code;
          std::memcpy(&code, p + 2 * c, 2);
          out[c] = (alpha && c == nc - 1) ? alpha_lut[code] : lut[code];
          const double raw = block.type == SampleType::kInt16 ? double(static_cast<std::int16_t>(code))
                                                              : double(code);
          all = all && raw == nodata;
        }
        valid = !all;
        break;
      }
      default: {
        bool match = float_nodata;
        for (int c = 0; c < nc; ++c) {
          float r;
          std::memcpy(&r, p + 4 * c, 4);
          match = match && r == nodata_f;
          out[c] = r * scale + offset;
        }
        valid = !match;
        break;
      }
    }
    for (int c = 0; c < nc; ++c) valid = valid && out[c] - out[c] == 0;  // finite
    if (!valid) return false;
    if (kPremultiply && alpha) {
      for (int c = 0; c < nc - 1; ++c) out[c] *= out[nc - 1];
    }
    return true;
  }
};

}  // namespace planet
