#include "planet/image_io.h"

#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

#include "atomic_file.h"
#include "oiio_module.h"
#include "srgb.h"

namespace planet {
namespace {

// The linear-light values half way between consecutive sRGB codes.
const std::array<float, 255>& SrgbDecisionLevels() {
  static const std::array<float, 255> levels = [] {
    std::array<float, 255> l{};
    for (int k = 0; k < 255; ++k) {
      const double c = (k + 0.5) / 255.0;
      l[k] = static_cast<float>(detail::SrgbToLinear(c));
    }
    return l;
  }();
  return levels;
}

// The OpenImageIO module, or std::runtime_error naming `path` when it is
// missing or left out of this build.
const detail::OiioApi& OiioFor(const std::string& path) {
  try {
    return detail::Oiio();
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("cannot write '" + path + "': " + e.what());
  }
}

// Writes a whole image through OpenImageIO, to a temporary file renamed
// into place.
void WriteWithOiio(const std::string& path, const char* format, const detail::OiioWriteSpec& spec,
                   const void* data) {
  const detail::OiioApi& oiio = OiioFor(path);
  const std::string tmp = internal::TempPathBeside(path);
  std::string why;
  detail::OiioWriter* out = oiio.create(tmp.c_str(), format, &spec, &why);
  bool ok = out && oiio.write_rows(out, 0, spec.height, data, &why);
  if (out) ok = oiio.finish(out, ok, &why) && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + (why.empty() ? "write failed" : why));
  }
  internal::RenameIntoPlace(tmp, path);
}

// A first guess of the code for each of 2^16 equal steps of linear light;
// a step is narrower than the gap between two decision levels (the smallest,
// near 0, is 1 / (255 * 12.92) = 3e-4 > 2^-16), so the guess is off by at
// most one code and one comparison corrects it.
struct SrgbEncoder {
  std::array<float, 256> levels{};  // levels[k]: decision level above code k (1 past the top)
  std::array<std::uint8_t, 65537> guess{};
  SrgbEncoder() {
    const auto& l = SrgbDecisionLevels();
    std::copy(l.begin(), l.end(), levels.begin());
    levels[255] = 2.0f;
    for (std::size_t i = 0; i < guess.size(); ++i) {
      const float v = static_cast<float>(i / 65536.0);
      guess[i] = static_cast<std::uint8_t>(std::upper_bound(l.begin(), l.end(), v) - l.begin());
    }
  }
  std::uint8_t operator()(float linear) const {
    if (!(linear > 0)) return 0;
    if (linear >= 1) return 255;
    const std::uint8_t code = guess[static_cast<std::size_t>(linear * 65536.0f)];
    return static_cast<std::uint8_t>(code + (linear >= levels[code]));
  }
};
const SrgbEncoder kSrgbEncoder;

}  // namespace

std::uint8_t LinearToSrgb8(float linear) { return kSrgbEncoder(linear); }

namespace {

// An 8-bit code of v in [0, 1] (clamped; NaN gives 0): sRGB-encoded, or
// v * 255 rounded.
template <bool kSrgb>
[[gnu::always_inline]] inline std::uint8_t EncodeChannel(float v) {
  v = v > 0 ? v : 0.0f;  // NaN too
  v = v < 1 ? v : 1.0f;
  if constexpr (kSrgb) {
    const std::uint8_t code = kSrgbEncoder.guess[static_cast<int>(v * 65536.0f)];
    return static_cast<std::uint8_t>(code + (v >= kSrgbEncoder.levels[code]));
  } else {
    return static_cast<std::uint8_t>(static_cast<double>(v) * 255 + 0.5);
  }
}

// EncodeRgba8 for NC channels.
template <int NC, bool kSrgb>
void EncodeRgba8As(const float* values, std::size_t n, std::uint8_t* out) {
  constexpr bool kAlpha = NC == 2 || NC == 4;
  constexpr int kColours = kAlpha ? NC - 1 : NC;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = values + i * NC;
    std::uint8_t* q = out + i * 4;
    if (p[0] != p[0]) {  // no data
      q[0] = q[1] = q[2] = q[3] = 0;
      continue;
    }
    for (int c = 0; c < 3; ++c) q[c] = EncodeChannel<kSrgb>(p[kColours == 1 ? 0 : c]);
    q[3] = kAlpha ? EncodeChannel<false>(p[NC - 1]) : 255;
  }
}

// EncodeRgb8 for NC (1 or 3) channels.
template <int NC, bool kSrgb>
void EncodeRgb8As(const float* values, std::size_t n, std::uint8_t* out) {
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = values + i * NC;
    std::uint8_t* q = out + i * 3;
    if (p[0] != p[0]) {  // no data: black
      q[0] = q[1] = q[2] = 0;
      continue;
    }
    for (int c = 0; c < 3; ++c) q[c] = EncodeChannel<kSrgb>(p[NC == 1 ? 0 : c]);
  }
}

template <int NC>
void EncodeRgba8As(const float* values, std::size_t n, bool srgb, std::uint8_t* out) {
  srgb ? EncodeRgba8As<NC, true>(values, n, out) : EncodeRgba8As<NC, false>(values, n, out);
}

}  // namespace

void EncodeRgba8(std::span<const float> values, int channels, bool srgb, std::uint8_t* out) {
  const std::size_t n = values.size() / channels;
  switch (channels) {
    case 1: EncodeRgba8As<1>(values.data(), n, srgb, out); break;
    case 2: EncodeRgba8As<2>(values.data(), n, srgb, out); break;
    case 3: EncodeRgba8As<3>(values.data(), n, srgb, out); break;
    default: EncodeRgba8As<4>(values.data(), n, srgb, out); break;
  }
}

void EncodeRgb8(std::span<const float> values, int channels, bool srgb, std::uint8_t* out) {
  if (channels != 1 && channels != 3) {
    throw std::invalid_argument("EncodeRgb8: " + std::to_string(channels) +
                                " channels (1 or 3 only: no alpha)");
  }
  const std::size_t n = values.size() / channels;
  if (channels == 1) {
    srgb ? EncodeRgb8As<1, true>(values.data(), n, out) : EncodeRgb8As<1, false>(values.data(), n, out);
  } else {
    srgb ? EncodeRgb8As<3, true>(values.data(), n, out) : EncodeRgb8As<3, false>(values.data(), n, out);
  }
}

std::vector<std::uint8_t> EncodeRgba8(std::span<const float> values, int channels, bool srgb) {
  std::vector<std::uint8_t> out(values.size() / channels * 4);
  EncodeRgba8(values, channels, srgb, out.data());
  return out;
}

namespace {

// Each 8-bit code's value: [0] code / 255, [1] sRGB decoded to linear light.
const std::array<std::array<float, 256>, 2> kCodeValues = [] {
  std::array<std::array<float, 256>, 2> v{};
  for (int k = 0; k < 256; ++k) {
    v[0][k] = static_cast<float>(k / 255.0);
    v[1][k] = static_cast<float>(detail::SrgbToLinear(k / 255.0));
  }
  return v;
}();

// RoundToRgba8Codes for NC (1 or 3) channels; `rgba`, if not null, gets
// the pixels' RGBA8 codes as EncodeRgba8 writes them.
template <int NC, bool kSrgb>
void RoundAs(float* values, std::size_t n, std::uint8_t* rgba) {
  const float* table = kCodeValues[kSrgb ? 1 : 0].data();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < n; ++i) {
    float* p = values + i * NC;
    std::uint8_t code[3];
    if (p[0] != p[0]) {
      for (int c = 0; c < NC; ++c) p[c] = nan;
      if (rgba) std::fill_n(rgba + i * 4, 4, std::uint8_t{0});
      continue;
    }
    for (int c = 0; c < NC; ++c) {
      code[c] = EncodeChannel<kSrgb>(p[c]);
      p[c] = table[code[c]];
    }
    if (rgba) {
      std::uint8_t* q = rgba + i * 4;
      for (int c = 0; c < 3; ++c) q[c] = code[NC == 1 ? 0 : c];
      q[3] = 255;
    }
  }
}

}  // namespace

float Rgba8CodeValue(std::uint8_t code, bool srgb) { return kCodeValues[srgb ? 1 : 0][code]; }

void RoundToRgba8Codes(std::span<float> values, int channels, bool srgb, std::uint8_t* rgba) {
  if (channels != 1 && channels != 3) {
    throw std::invalid_argument("RoundToRgba8Codes: " + std::to_string(channels) +
                                " channels (1 or 3 only: alpha is not stored exactly)");
  }
  const std::size_t n = values.size() / channels;
  if (channels == 1) {
    srgb ? RoundAs<1, true>(values.data(), n, rgba) : RoundAs<1, false>(values.data(), n, rgba);
  } else {
    srgb ? RoundAs<3, true>(values.data(), n, rgba) : RoundAs<3, false>(values.data(), n, rgba);
  }
}

void WriteFloatTiff(const std::string& path, int width, int height, int channels,
                    std::span<const float> values) {
  detail::OiioWriteSpec spec{width, height, channels, true};
  spec.compression = "none";
  WriteWithOiio(path, "tiff", spec, values.data());
}

void WriteTiff8(const std::string& path, int width, int height, int channels,
                std::span<const std::uint8_t> pixels) {
  detail::OiioWriteSpec spec{width, height, channels, false};
  spec.compression = "none";
  if (channels == 2 || channels == 4) spec.alpha_channel = channels - 1;
  WriteWithOiio(path, "tiff", spec, pixels.data());
}

void WritePng8(const std::string& path, int width, int height, int channels,
               std::span<const std::uint8_t> pixels, int compression) {
  detail::OiioWriteSpec spec{width, height, channels, false};
  spec.png_compression = compression;
  WriteWithOiio(path, "png", spec, pixels.data());
}

// TIFFs are written with libtiff, uncompressed, in strips of kStripRows
// rows handed to libtiff as they are (no copies: TIFFWriteRawStrip), so
// that writing costs little beside resampling; PNGs through OpenImageIO.
constexpr int kStripRows = 32;

struct ImageWriter::Impl {
  std::string path, tmp;
  int width = 0, height = 0;
  std::size_t row_bytes = 0;
  int next_row = 0;  // the next row WriteRows expects
  // PNG:
  detail::OiioWriter* out = nullptr;
  // TIFF:
  TIFF* tiff = nullptr;
  std::vector<unsigned char> partial;  // rows of a strip not yet complete
  bool committed = false;

  [[noreturn]] void Fail(const std::string& why) const {
    throw std::runtime_error("cannot write '" + path + "': " + why);
  }
  void WriteStrip(int first_row, const unsigned char* data, int rows) {
    const tmsize_t bytes = static_cast<tmsize_t>(row_bytes * rows);
    if (TIFFWriteRawStrip(tiff, static_cast<std::uint32_t>(first_row / kStripRows),
                          const_cast<unsigned char*>(data), bytes) != bytes) {
      Fail("write failed (disk full?)");
    }
  }
};

ImageWriter::ImageWriter(const std::string& path, int width, int height, int channels,
                         Sample sample)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.tmp = internal::TempPathBeside(path);
  m.width = width;
  m.height = height;
  const int bits = sample == Sample::kUInt8 ? 8 : 32;
  m.row_bytes = static_cast<std::size_t>(width) * channels * (bits / 8);
  const bool alpha = sample == Sample::kUInt8 && (channels == 2 || channels == 4);
  const bool png = path.size() > 4 && path.compare(path.size() - 4, 4, ".png") == 0;
  if (png) {
    detail::OiioWriteSpec spec{width, height, channels, sample != Sample::kUInt8};
    spec.png_compression = 1;
    if (alpha) spec.alpha_channel = channels - 1;
    std::string why;
    m.out = OiioFor(path).create(m.tmp.c_str(), "png", &spec, &why);
    if (!m.out) {
      std::remove(m.tmp.c_str());
      m.Fail(why.empty() ? "cannot create the file" : why);
    }
    return;
  }
  m.tiff = TIFFOpen(m.tmp.c_str(), "w");
  if (!m.tiff) m.Fail(std::strerror(errno));
  TIFF* t = m.tiff;
  TIFFSetField(t, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(width));
  TIFFSetField(t, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(height));
  TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, static_cast<std::uint16_t>(channels));
  TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, static_cast<std::uint16_t>(bits));
  TIFFSetField(t, TIFFTAG_SAMPLEFORMAT,
               static_cast<std::uint16_t>(bits == 8 ? SAMPLEFORMAT_UINT : SAMPLEFORMAT_IEEEFP));
  TIFFSetField(t, TIFFTAG_PLANARCONFIG, static_cast<std::uint16_t>(PLANARCONFIG_CONTIG));
  TIFFSetField(t, TIFFTAG_PHOTOMETRIC, static_cast<std::uint16_t>(
                                           channels >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK));
  if (channels == 2 || channels == 4) {
    // Colour is not premultiplied (EncodeRgba8); float extra channels are data.
    const std::uint16_t extra = alpha ? EXTRASAMPLE_UNASSALPHA : EXTRASAMPLE_UNSPECIFIED;
    TIFFSetField(t, TIFFTAG_EXTRASAMPLES, static_cast<std::uint16_t>(1), &extra);
  }
  TIFFSetField(t, TIFFTAG_COMPRESSION, static_cast<std::uint16_t>(COMPRESSION_NONE));
  TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, static_cast<std::uint32_t>(kStripRows));
}

ImageWriter::~ImageWriter() {
  if (!impl_->committed) {
    std::string why;
    if (impl_->out) detail::Oiio().finish(impl_->out, false, &why);
    if (impl_->tiff) TIFFClose(impl_->tiff);
    std::remove(impl_->tmp.c_str());
  }
}

void ImageWriter::WriteRows(int y0, int y1, const void* data) {
  Impl& m = *impl_;
  if (y0 != m.next_row || y1 < y0 || y1 > m.height) {
    m.Fail("rows " + std::to_string(y0) + ".." + std::to_string(y1) + " out of order");
  }
  m.next_row = y1;
  if (m.out) {
    std::string why;
    if (!detail::Oiio().write_rows(m.out, y0, y1, data, &why)) m.Fail(why);
    return;
  }
  const auto* p = static_cast<const unsigned char*>(data);
  int y = y0;
  // Complete a strip begun by an earlier call.
  if (!m.partial.empty()) {
    const int have = y % kStripRows;
    const int take = std::min(y1, y + (kStripRows - have)) - y;
    m.partial.insert(m.partial.end(), p, p + m.row_bytes * take);
    p += m.row_bytes * take;
    y += take;
    if (y % kStripRows == 0 || y == m.height) {
      m.WriteStrip(y - static_cast<int>(m.partial.size() / m.row_bytes), m.partial.data(),
                   static_cast<int>(m.partial.size() / m.row_bytes));
      m.partial.clear();
    }
  }
  // Whole strips straight from the caller's rows.
  while (y < y1 && (y1 - y >= kStripRows || y1 == m.height)) {
    const int rows = std::min(kStripRows, y1 - y);
    m.WriteStrip(y, p, rows);
    p += m.row_bytes * rows;
    y += rows;
  }
  if (y < y1) m.partial.assign(p, p + m.row_bytes * (y1 - y));
}

void ImageWriter::Commit() {
  Impl& m = *impl_;
  if (m.next_row != m.height) m.Fail("only " + std::to_string(m.next_row) + " rows written");
  if (m.out) {
    std::string why;
    detail::OiioWriter* out = std::exchange(m.out, nullptr);
    if (!detail::Oiio().finish(out, true, &why)) m.Fail(why.empty() ? "write failed" : why);
  } else {
    const bool ok = TIFFFlush(m.tiff) == 1;
    TIFFClose(m.tiff);
    m.tiff = nullptr;
    if (!ok) m.Fail("write failed (disk full?)");
  }
  internal::RenameIntoPlace(m.tmp, m.path);
  m.committed = true;
}

void WriteFileAtomically(const std::string& path, std::span<const std::uint8_t> bytes) {
  internal::WriteAtomically(path, bytes);
}

}  // namespace planet
