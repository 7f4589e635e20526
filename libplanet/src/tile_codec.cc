// Tile bytes: PNG (written directly with libdeflate, read with libpng;
// fixed settings, so that equal tiles give equal bytes), raw, zlib- and
// zstd-compressed float32.
#include <libdeflate.h>
#include <png.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

#include "planet/raster.h"
#include "planet/tile_codec.h"

namespace planet {
namespace {

static_assert(std::endian::native == std::endian::little,
              "tile encodings are little-endian; a big-endian port must swap bytes");

// Deflate level (libdeflate) of PNG and deflate tiles: level 1 is ~2x faster
// than level 2 for 5% more bytes.
constexpr int kZlibLevel = 1;
// Zstandard: level -3 (a fast level) with a hash table of 2^8 entries, 1
// KiB (the default for a 266 KB input is 2^13, 32 KiB, which competes with
// the planes for L1; 2^10 to 2^16 measured slower) and matches of 7 bytes or
// more (shorter ones rarely pay on byte planes). On 300 SRTM tiles (one
// thread, one process, one run): level -5 with its own tables (the setting
// before) 78-79 ms, 51.7 MB; this 55-56 ms, 52.0 MB; level -5 with these
// tables 48 ms, 53.1 MB. The frames are ordinary ones: readers need nothing
// new.
constexpr int kZstdLevel = -3;
constexpr int kZstdHashLog = 8;
constexpr int kZstdMinMatch = 7;

// Byte planes of little-endian float32 samples (and back): exponents and
// high mantissa bytes of terrain vary slowly, and compress to little.
void SplitPlanes(const std::uint8_t* in, std::size_t samples, std::uint8_t* out) {
  for (std::size_t i = 0; i < samples; ++i) {
    for (int b = 0; b < 4; ++b) out[b * samples + i] = in[4 * i + b];
  }
}
void JoinPlanes(const std::uint8_t* in, std::size_t samples, std::uint8_t* out) {
  for (std::size_t i = 0; i < samples; ++i) {
    for (int b = 0; b < 4; ++b) out[4 * i + b] = in[b * samples + i];
  }
}

void PngError(png_structp png, png_const_charp msg) {
  auto* why = static_cast<std::string*>(png_get_error_ptr(png));
  if (why) *why = msg;
  png_longjmp(png, 1);
}
void PngWarning(png_structp, png_const_charp) {}

// One libdeflate compressor per thread at level `level` (allocating one
// costs more than compressing a tile).
libdeflate_compressor* Compressor(int level) {
  struct Holder {
    libdeflate_compressor* c[13] = {};
    ~Holder() {
      for (auto* p : c) libdeflate_free_compressor(p);
    }
  };
  thread_local Holder h;
  if (!h.c[level]) h.c[level] = libdeflate_alloc_compressor(level);
  if (!h.c[level]) throw std::runtime_error("libdeflate: out of memory");
  return h.c[level];
}

// One Zstandard compression context per thread (ZSTD_compress makes and
// frees one per call: its tables' fresh pages cost more than a fast level's
// compression). The frames are the same bytes.
ZSTD_CCtx* ZstdContext() {
  struct Holder {
    ZSTD_CCtx* c = ZSTD_createCCtx();
    bool set = false;
    ~Holder() { ZSTD_freeCCtx(c); }
  };
  thread_local Holder h;
  if (!h.c) throw std::runtime_error("zstd: out of memory");
  if (!h.set) {
    // Sticky: every frame of this context is made with them.
    for (const auto& [param, value] : {std::pair{ZSTD_c_compressionLevel, kZstdLevel},
                                       std::pair{ZSTD_c_hashLog, kZstdHashLog},
                                       std::pair{ZSTD_c_minMatch, kZstdMinMatch}}) {
      if (ZSTD_isError(ZSTD_CCtx_setParameter(h.c, param, value))) {
        throw std::runtime_error("zstd: cannot set compression parameters");
      }
    }
    h.set = true;
  }
  return h.c;
}

// And one decompression context per thread.
ZSTD_DCtx* ZstdDecoder() {
  struct Holder {
    ZSTD_DCtx* d = ZSTD_createDCtx();
    ~Holder() { ZSTD_freeDCtx(d); }
  };
  thread_local Holder h;
  if (!h.d) throw std::runtime_error("zstd: out of memory");
  return h.d;
}

std::vector<std::uint8_t> ZlibCompress(const std::uint8_t* data, std::size_t n) {
  libdeflate_compressor* c = Compressor(kZlibLevel);
  std::vector<std::uint8_t> out(libdeflate_zlib_compress_bound(c, n));
  const std::size_t len = libdeflate_zlib_compress(c, data, n, out.data(), out.size());
  if (len == 0) throw std::runtime_error("libdeflate: compression failed");
  out.resize(len);
  return out;
}

void PutBigEndian32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

void PutChunk(std::vector<std::uint8_t>& out, const char type[4], const std::uint8_t* data,
              std::size_t n) {
  PutBigEndian32(out, static_cast<std::uint32_t>(n));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data, data + n);
  PutBigEndian32(out, static_cast<std::uint32_t>(
                          crc32_z(0, out.data() + start, out.size() - start)));
}

// A PNG of size x size pixels, `channels` (4: RGBA, 1: grey) of `bit_depth`
// bits (16-bit samples given in native order), written directly: every row
// with filter Up (cheap, and as good as adaptive filtering on terrain and
// photographs), one IDAT chunk compressed by libdeflate, no ancillary
// chunks. About 2.5 times faster than libpng with zlib at level 1, and
// smaller. With `drop_alpha` (8-bit RGBA whose alpha is 255 throughout)
// the PNG is RGB (colour type 2): a quarter fewer bytes to compress, and
// 13% smaller tiles on Blue Marble imagery.
std::vector<std::uint8_t> EncodePng(int size, int channels, int bit_depth,
                                    const std::uint8_t* pixels, bool drop_alpha = false) {
  const std::size_t bytes_per_sample = bit_depth / 8;
  const std::size_t row = static_cast<std::size_t>(size) * channels * bytes_per_sample;
  const std::size_t out_row = drop_alpha ? static_cast<std::size_t>(size) * 3 : row;
  std::vector<std::uint8_t> filtered((out_row + 1) * size);
  for (int y = 0; y < size; ++y) {
    std::uint8_t* out = filtered.data() + y * (out_row + 1);
    out[0] = 2;  // Up
    const std::uint8_t* cur = pixels + y * row;
    const std::uint8_t* prev = y > 0 ? pixels + (y - 1) * row : nullptr;
    if (drop_alpha) {
      for (int x = 0; x < size; ++x) {
        for (int c = 0; c < 3; ++c) {
          out[1 + 3 * x + c] = static_cast<std::uint8_t>(cur[4 * x + c] - (prev ? prev[4 * x + c] : 0));
        }
      }
    } else if (bytes_per_sample == 1) {
      for (std::size_t i = 0; i < row; ++i) {
        out[1 + i] = static_cast<std::uint8_t>(cur[i] - (prev ? prev[i] : 0));
      }
    } else {  // 16-bit: PNG stores big-endian; filter the swapped bytes
      for (std::size_t i = 0; i < row; i += 2) {
        const std::uint8_t hi = cur[i + 1], lo = cur[i];
        const std::uint8_t phi = prev ? prev[i + 1] : 0, plo = prev ? prev[i] : 0;
        out[1 + i] = static_cast<std::uint8_t>(hi - phi);
        out[2 + i] = static_cast<std::uint8_t>(lo - plo);
      }
    }
  }
  const std::vector<std::uint8_t> idat = ZlibCompress(filtered.data(), filtered.size());
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  png.reserve(idat.size() + 64);
  std::vector<std::uint8_t> ihdr;
  PutBigEndian32(ihdr, static_cast<std::uint32_t>(size));
  PutBigEndian32(ihdr, static_cast<std::uint32_t>(size));
  ihdr.push_back(static_cast<std::uint8_t>(bit_depth));
  ihdr.push_back(drop_alpha ? 2 : channels == 4 ? 6 : 0);  // colour type: RGB, RGBA or grey
  ihdr.insert(ihdr.end(), {0, 0, 0});     // deflate, adaptive filtering, no interlace
  PutChunk(png, "IHDR", ihdr.data(), ihdr.size());
  PutChunk(png, "IDAT", idat.data(), idat.size());
  PutChunk(png, "IEND", nullptr, 0);
  return png;
}

struct PngReadState {
  const std::uint8_t* data;
  std::size_t size, pos;
};

void PngRead(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<PngReadState*>(png_get_io_ptr(png));
  if (s->size - s->pos < n) png_error(png, "truncated data");
  std::memcpy(out, s->data + s->pos, n);
  s->pos += n;
}

// Decodes a PNG that must be size x size with `channels` of `bit_depth`;
// returns the pixels (16-bit in native order).
std::vector<std::uint8_t> DecodePng(std::span<const std::uint8_t> bytes, int size, int channels,
                                    int bit_depth, const std::string& what) {
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0) {
    throw InputError(what + ": not a PNG");
  }
  std::string why;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &why, PngError, PngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw std::runtime_error("PNG decoder: out of memory");
  }
  PngReadState state{bytes.data(), bytes.size(), 0};
  const std::size_t row_bytes = static_cast<std::size_t>(size) * channels * (bit_depth / 8);
  std::vector<std::uint8_t> pixels(row_bytes * size);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw InputError(what + ": corrupt PNG (" + why + ")");
  }
  png_set_read_fn(png, &state, PngRead);
  png_read_info(png, info);
  png_uint_32 w = 0, h = 0;
  int depth = 0, colour = 0;
  png_get_IHDR(png, info, &w, &h, &depth, &colour, nullptr, nullptr, nullptr);
  const int want_colour = channels == 4 ? PNG_COLOR_TYPE_RGBA : PNG_COLOR_TYPE_GRAY;
  // RGBA tiles may be stored as RGB where every pixel is opaque (format
  // version 2): read with alpha 255 added.
  const bool opaque_rgb = channels == 4 && bit_depth == 8 && colour == PNG_COLOR_TYPE_RGB;
  if (static_cast<int>(w) != size || static_cast<int>(h) != size || depth != bit_depth ||
      (colour != want_colour && !opaque_rgb)) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw InputError(what + ": PNG is " + std::to_string(w) + "x" + std::to_string(h) + ", " +
                     std::to_string(depth) + "-bit, colour type " + std::to_string(colour) +
                     "; the manifest asks for " + std::to_string(size) + "x" +
                     std::to_string(size) + ", " + std::to_string(bit_depth) + "-bit");
  }
  if (bit_depth == 16) png_set_swap(png);
  if (opaque_rgb) png_set_add_alpha(png, 0xff, PNG_FILLER_AFTER);
  for (int y = 0; y < size; ++y) png_read_row(png, pixels.data() + y * row_bytes, nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return pixels;
}

std::int16_t QuantizeInt16(const TileFormat& f, float v) {
  if (!(v == v)) return std::numeric_limits<std::int16_t>::min();
  const double code = std::nearbyint((static_cast<double>(v) - f.offset) / f.scale);
  return static_cast<std::int16_t>(std::clamp(code, -32767.0, 32767.0));
}

float DequantizeInt16(const TileFormat& f, std::int16_t code) {
  if (code == std::numeric_limits<std::int16_t>::min()) {
    return std::numeric_limits<float>::quiet_NaN();
  }
  return static_cast<float>(code * f.scale + f.offset);
}

void CheckSize(const TileFormat& f, std::size_t n, const char* what) {
  if (!f.valid()) throw std::invalid_argument("tile format: invalid type/encoding pair");
  if (n != f.sample_count()) {
    throw std::invalid_argument(std::string(what) + ": expected " +
                                std::to_string(f.sample_count()) + " samples, got " +
                                std::to_string(n));
  }
}

}  // namespace

const char* TileDataTypeName(TileDataType type) {
  switch (type) {
    case TileDataType::kRgba8: return "rgba8";
    case TileDataType::kFloat32: return "float32";
    case TileDataType::kInt16: return "int16";
  }
  return "unknown";
}

std::optional<TileDataType> ParseTileDataType(std::string_view name) {
  for (auto t : {TileDataType::kRgba8, TileDataType::kFloat32, TileDataType::kInt16}) {
    if (name == TileDataTypeName(t)) return t;
  }
  return std::nullopt;
}

const char* TileEncodingName(TileEncoding encoding) {
  switch (encoding) {
    case TileEncoding::kPng: return "png";
    case TileEncoding::kRaw: return "raw";
    case TileEncoding::kDeflate: return "deflate";
    case TileEncoding::kZstd: return "zstd";
  }
  return "unknown";
}

std::optional<TileEncoding> ParseTileEncoding(std::string_view name) {
  for (auto e : {TileEncoding::kPng, TileEncoding::kRaw, TileEncoding::kDeflate,
                 TileEncoding::kZstd}) {
    if (name == TileEncodingName(e)) return e;
  }
  return std::nullopt;
}

bool TileFormat::valid() const {
  if (layout.tile_size < 1 || layout.border < 0) return false;
  switch (type) {
    case TileDataType::kRgba8: return encoding == TileEncoding::kPng;
    case TileDataType::kInt16:
      return encoding == TileEncoding::kPng && scale > 0 && std::isfinite(scale) &&
             std::isfinite(offset);
    case TileDataType::kFloat32: return encoding != TileEncoding::kPng;
  }
  return false;
}

const char* TileFormat::extension() const {
  switch (encoding) {
    case TileEncoding::kPng: return "png";
    case TileEncoding::kRaw: return "f32";
    case TileEncoding::kDeflate: return "f32z";
    case TileEncoding::kZstd: return "f32s";
  }
  return "bin";
}

void RoundToStoredValues(const TileFormat& format, std::span<float> values) {
  if (format.type == TileDataType::kRgba8) {
    throw std::invalid_argument("RoundToStoredValues: the format holds imagery");
  }
  if (format.type != TileDataType::kInt16) return;
  for (float& v : values) v = DequantizeInt16(format, QuantizeInt16(format, v));
}

TileValueRange ElevationTileRange(const TileFormat& format, std::span<const float> values) {
  CheckSize(format, values.size(), "elevation tile");
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  if (format.type == TileDataType::kInt16) {
    for (float v : values) {
      v = DequantizeInt16(format, QuantizeInt16(format, v));
      if (v == v) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  } else {
    // NaN (no data) fails both comparisons and leaves the range alone.
    // Four lanes at a time (GCC/Clang vector types: minps/maxps on x86,
    // which keep exactly these comparisons' semantics).
    typedef float Lanes __attribute__((vector_size(16)));
    constexpr std::size_t kLanes = 4;
    Lanes los = {lo, lo, lo, lo}, his = {hi, hi, hi, hi};
    const std::size_t whole = values.size() / kLanes * kLanes;
    for (std::size_t i = 0; i < whole; i += kLanes) {
      Lanes v;
      std::memcpy(&v, values.data() + i, sizeof v);
      los = v < los ? v : los;
      his = v > his ? v : his;
    }
    for (std::size_t i = whole; i < values.size(); ++i) {
      const float v = values[i];
      lo = v < lo ? v : lo;
      hi = v > hi ? v : hi;
    }
    for (std::size_t k = 0; k < kLanes; ++k) {
      lo = los[k] < lo ? los[k] : lo;
      hi = his[k] > hi ? his[k] : hi;
    }
  }
  if (lo > hi) lo = hi = std::numeric_limits<float>::quiet_NaN();
  return {lo, hi};
}

EncodedTile EncodeElevationTile(const TileFormat& format, std::span<const float> values) {
  CheckSize(format, values.size(), "elevation tile");
  if (format.type == TileDataType::kRgba8) {
    throw std::invalid_argument("EncodeElevationTile: the format holds imagery");
  }
  EncodedTile t;
  t.range = ElevationTileRange(format, values);
  const int size = format.stored_size();
  if (format.type == TileDataType::kInt16) {
    // PNG samples are unsigned: the int16 code's bits with the sign flipped
    // (code + 32768), so that codes sort as samples do.
    std::vector<std::uint16_t> codes(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      codes[i] = static_cast<std::uint16_t>(QuantizeInt16(format, values[i]) + 32768);
    }
    t.bytes = EncodePng(size, 1, 16, reinterpret_cast<const std::uint8_t*>(codes.data()));
    return t;
  }
  const auto* raw = reinterpret_cast<const std::uint8_t*>(values.data());
  const std::size_t n = values.size() * sizeof(float);
  if (format.encoding == TileEncoding::kRaw) {
    t.bytes.assign(raw, raw + n);
    return t;
  }
  if (format.encoding == TileEncoding::kZstd) {
    // Per-thread scratch for the planes and the frame (fresh, zero-filled
    // vectors of a tile's size each time cost a tenth of the compression).
    thread_local std::vector<std::uint8_t> planes, frame;
    if (planes.size() < n) planes.resize(n);
    if (frame.size() < ZSTD_compressBound(n)) frame.resize(ZSTD_compressBound(n));
    SplitPlanes(raw, values.size(), planes.data());
    const std::size_t len =
        ZSTD_compress2(ZstdContext(), frame.data(), frame.size(), planes.data(), n);
    if (ZSTD_isError(len)) throw std::runtime_error("zstd: compression failed");
    t.bytes.assign(frame.data(), frame.data() + len);
    return t;
  }
  t.bytes = ZlibCompress(raw, n);
  return t;
}

EncodedTile EncodeImageryTile(const TileFormat& format, std::span<const std::uint8_t> rgba) {
  CheckSize(format, rgba.size(), "imagery tile");
  if (format.type != TileDataType::kRgba8) {
    throw std::invalid_argument("EncodeImageryTile: the format holds elevation");
  }
  EncodedTile t;
  t.range = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::quiet_NaN()};
  bool opaque = true;
  for (std::size_t i = 3; i < rgba.size(); i += 4) opaque &= rgba[i] == 255;
  t.bytes = EncodePng(format.stored_size(), 4, 8, rgba.data(), opaque);
  return t;
}

TileImage DecodeTile(const TileFormat& format, std::span<const std::uint8_t> bytes,
                     const std::string& what) {
  if (!format.valid()) throw InputError(what + ": invalid tile format");
  TileImage img;
  img.size = format.stored_size();
  img.channels = format.channels();
  img.values.resize(format.sample_count());
  const std::size_t n = img.values.size();
  switch (format.type) {
    case TileDataType::kRgba8: {
      const auto px = DecodePng(bytes, img.size, 4, 8, what);
      for (std::size_t i = 0; i < n; ++i) img.values[i] = px[i];
      break;
    }
    case TileDataType::kInt16: {
      const auto px = DecodePng(bytes, img.size, 1, 16, what);
      for (std::size_t i = 0; i < n; ++i) {
        std::uint16_t s;
        std::memcpy(&s, px.data() + 2 * i, 2);
        img.values[i] = DequantizeInt16(format, static_cast<std::int16_t>(s - 32768));
      }
      break;
    }
    case TileDataType::kFloat32: {
      auto* out = reinterpret_cast<std::uint8_t*>(img.values.data());
      const std::size_t want = n * sizeof(float);
      if (format.encoding == TileEncoding::kRaw) {
        if (bytes.size() != want) {
          throw InputError(what + ": " + std::to_string(bytes.size()) + " bytes, expected " +
                           std::to_string(want));
        }
        std::memcpy(out, bytes.data(), want);
      } else if (format.encoding == TileEncoding::kZstd) {
        std::vector<std::uint8_t> planes(want);
        const std::size_t len = ZSTD_decompressDCtx(ZstdDecoder(), planes.data(), want, bytes.data(), bytes.size());
        if (ZSTD_isError(len) || len != want) {
          throw InputError(what + ": corrupt or truncated zstd data");
        }
        JoinPlanes(planes.data(), n, out);
      } else {
        uLongf len = want;
        if (uncompress(out, &len, bytes.data(), bytes.size()) != Z_OK || len != want) {
          throw InputError(what + ": corrupt or truncated zlib data");
        }
      }
      break;
    }
  }
  return img;
}

}  // namespace planet
