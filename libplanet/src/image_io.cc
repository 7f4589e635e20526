#include "planet/image_io.h"


#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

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

std::string TempPathFor(const std::string& path) {
  return path + ".tmp-" + std::to_string(getpid());
}

void RenameIntoPlace(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + why);
  }
}

void WriteWithOiio(const std::string& path, const std::string& format_hint,
                   const OIIO::ImageSpec& spec, const void* data) {
  const std::string tmp = TempPathFor(path);
  auto out = OIIO::ImageOutput::create(format_hint);
  if (!out || !out->open(tmp, spec) || !out->write_image(spec.format, data) || !out->close()) {
    std::string why = out ? out->geterror() : OIIO::geterror();
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + (why.empty() ? "write failed" : why));
  }
  RenameIntoPlace(tmp, path);
}

// A first guess of the code for each of 2^16 equal steps of linear light;
// a step is narrower than the gap between two decision levels (the smallest,
// near 0, is 1 / (255 * 12.92) = 3e-4 > 2^-16), so the guess is off by at
// most one code and one comparison corrects it.
struct SrgbEncoder {
  std::array<float, 256> levels{};  // levels[k]: decision level above code k (1 past the top)
  std::vector<std::uint8_t> guess = std::vector<std::uint8_t>(65537);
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
const SrgbEncoder kSrgb;

}  // namespace

std::uint8_t LinearToSrgb8(float linear) { return kSrgb(linear); }

std::vector<std::uint8_t> EncodeRgba8(std::span<const float> values, int channels, bool srgb) {
  const std::size_t n = values.size() / channels;
  std::vector<std::uint8_t> out(n * 4);
  const bool alpha = channels == 2 || channels == 4;
  const int colours = alpha ? channels - 1 : channels;
  auto encode = [srgb](float v) -> std::uint8_t {
    if (srgb) return kSrgb(v);
    return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255));
  };
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = values.data() + i * channels;
    std::uint8_t* q = out.data() + i * 4;
    if (std::isnan(p[0])) {
      q[0] = q[1] = q[2] = q[3] = 0;
      continue;
    }
    for (int c = 0; c < 3; ++c) q[c] = encode(p[colours == 1 ? 0 : c]);
    q[3] = alpha ? static_cast<std::uint8_t>(std::lround(std::clamp(p[channels - 1], 0.0f, 1.0f) * 255))
                 : 255;
  }
  return out;
}

void WriteFloatTiff(const std::string& path, int width, int height, int channels,
                    std::span<const float> values) {
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::FLOAT);
  spec.attribute("compression", "none");
  WriteWithOiio(path, "tiff", spec, values.data());
}

void WriteTiff8(const std::string& path, int width, int height, int channels,
                std::span<const std::uint8_t> pixels) {
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  spec.attribute("compression", "none");
  if (channels == 2 || channels == 4) spec.alpha_channel = channels - 1;
  WriteWithOiio(path, "tiff", spec, pixels.data());
}

void WritePng8(const std::string& path, int width, int height, int channels,
               std::span<const std::uint8_t> pixels, int compression) {
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", compression);
  WriteWithOiio(path, "png", spec, pixels.data());
}

struct ImageWriter::Impl {
  std::string path, tmp;
  std::unique_ptr<OIIO::ImageOutput> out;
  OIIO::TypeDesc type;
  bool committed = false;
};

ImageWriter::ImageWriter(const std::string& path, int width, int height, int channels,
                         Sample sample)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->tmp = TempPathFor(path);
  impl_->type = sample == Sample::kUInt8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT;
  const bool png = path.size() > 4 && path.compare(path.size() - 4, 4, ".png") == 0;
  OIIO::ImageSpec spec(width, height, channels, impl_->type);
  if (png) {
    spec.attribute("png:compressionLevel", 1);
  } else {
    spec.attribute("compression", "none");
  }
  if (sample == Sample::kUInt8 && (channels == 2 || channels == 4)) spec.alpha_channel = channels - 1;
  impl_->out = OIIO::ImageOutput::create(png ? "png" : "tiff");
  if (!impl_->out || !impl_->out->open(impl_->tmp, spec)) {
    const std::string why = impl_->out ? impl_->out->geterror() : OIIO::geterror();
    std::remove(impl_->tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + why);
  }
}

ImageWriter::~ImageWriter() {
  if (!impl_->committed) {
    if (impl_->out) impl_->out->close();
    std::remove(impl_->tmp.c_str());
  }
}

void ImageWriter::WriteRows(int y0, int y1, const void* data) {
  if (!impl_->out->write_scanlines(y0, y1, 0, impl_->type, data)) {
    throw std::runtime_error("cannot write '" + impl_->path + "': " + impl_->out->geterror());
  }
}

void ImageWriter::Commit() {
  if (!impl_->out->close()) {
    throw std::runtime_error("cannot write '" + impl_->path + "': " + impl_->out->geterror());
  }
  impl_->out.reset();
  RenameIntoPlace(impl_->tmp, impl_->path);
  impl_->committed = true;
}

void WriteFileAtomically(const std::string& path, std::span<const std::uint8_t> bytes) {
  const std::string tmp = TempPathFor(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write '" + path + "': " + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + std::strerror(errno));
  }
  RenameIntoPlace(tmp, path);
}

}  // namespace planet
