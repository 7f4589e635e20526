// JPEG (libjpeg-turbo) and PNG (libpng) files decoded row by row.
//
// Both libraries report errors by longjmp: every function below that calls
// them and sets a jump point holds only trivially destructible locals, and
// sets its own jump point after any call that sets another.
#include "raster_stream.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <vector>

#include <jerror.h>
#include <jpeglib.h>

#include "planet/error.h"

namespace planet::internal {
namespace {

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// The file's first bytes.
bool StartsWith(std::FILE* f, const unsigned char* magic, std::size_t n) {
  unsigned char head[8] = {};
  std::rewind(f);
  const bool ok = std::fread(head, 1, n, f) == n && std::memcmp(head, magic, n) == 0;
  std::rewind(f);
  return ok;
}

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// What both decoders share: the image's size and the row the decoder is
// at; a read of rows it has passed starts it again from the top.
class RowDecoder : public StreamPixels {
 public:
  // Reads the header and starts decoding at row 0: false (and *why) for a
  // corrupt file; *usable false for one this reader does not take.
  virtual bool Start(bool* usable, std::string* why) = 0;

  bool ReadRows(int y0, int y1, unsigned char* out, std::string* why) final {
    if (y0 < next_) {
      bool usable = true;
      if (!Start(&usable, why)) return false;
    }
    return Decode(y0, y1, out, why);
  }
  int next_row() const final { return next_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }

 protected:
  // Rows [y0, y1) from row next_ <= y0 on (rows before y0 decoded into
  // scratch_ or skipped); on failure next_ passes the end, so that the next
  // read starts again.
  virtual bool Decode(int y0, int y1, unsigned char* out, std::string* why) = 0;

  int width_ = 0, height_ = 0, channels_ = 0, next_ = 0;
  std::vector<unsigned char> scratch_;
};

// ---------------------------------------------------------------------------
// JPEG.

struct JpegError {
  jpeg_error_mgr mgr;  // first: libjpeg's pointer to it is ours
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool truncated;
};

extern "C" void JpegErrorExit(j_common_ptr c) {
  JpegError* e = reinterpret_cast<JpegError*>(c->err);
  (*c->err->format_message)(c, e->message);
  std::longjmp(e->jump, 1);
}

// Warnings: only "premature end of data" (libjpeg pads the rest with grey)
// makes the file unusable.
extern "C" void JpegEmitMessage(j_common_ptr c, int level) {
  JpegError* e = reinterpret_cast<JpegError*>(c->err);
  if (level < 0 && c->err->msg_code == JWRN_JPEG_EOF) e->truncated = true;
}

class JpegStream final : public RowDecoder {
 public:
  JpegStream(File file, std::string path) : file_(std::move(file)), path_(std::move(path)) {
    cinfo_.err = jpeg_std_error(&error_.mgr);
    error_.mgr.error_exit = JpegErrorExit;
    error_.mgr.emit_message = JpegEmitMessage;
    error_.truncated = false;
    error_.message[0] = '\0';
  }
  ~JpegStream() override {
    if (created_) jpeg_destroy_decompress(&cinfo_);
  }

  bool Start(bool* usable, std::string* why) override {
    *usable = true;
    if (setjmp(error_.jump)) {
      *why = error_.message;
      return false;
    }
    if (!created_) {
      jpeg_create_decompress(&cinfo_);
      created_ = true;
    } else {
      jpeg_abort_decompress(&cinfo_);
    }
    std::rewind(file_.get());
    jpeg_stdio_src(&cinfo_, file_.get());
    error_.truncated = false;
    jpeg_read_header(&cinfo_, TRUE);
    if (error_.truncated) {
      *why = "premature end of JPEG data";
      return false;
    }
    if (cinfo_.data_precision != 8 ||
        (cinfo_.jpeg_color_space != JCS_GRAYSCALE && cinfo_.jpeg_color_space != JCS_YCbCr &&
         cinfo_.jpeg_color_space != JCS_RGB)) {
      *usable = false;  // CMYK, YCCK, 12-bit: OpenImageIO's
      return false;
    }
    cinfo_.out_color_space = cinfo_.jpeg_color_space == JCS_GRAYSCALE ? JCS_GRAYSCALE : JCS_RGB;
    jpeg_start_decompress(&cinfo_);
    width_ = static_cast<int>(cinfo_.output_width);
    height_ = static_cast<int>(cinfo_.output_height);
    channels_ = cinfo_.output_components;
    next_ = 0;
    return true;
  }


 private:
  bool Decode(int y0, int y1, unsigned char* out, std::string* why) override {
    if (setjmp(error_.jump)) {
      *why = error_.message;
      next_ = height_ + 1;  // start again next time
      return false;
    }
    // Rows before y0: skipped (entropy decoding only) where libjpeg can,
    // else decoded into one scratch row.
    if (y0 > next_ && !cinfo_.progressive_mode && !cinfo_.buffered_image) {
      next_ += static_cast<int>(jpeg_skip_scanlines(&cinfo_, static_cast<JDIMENSION>(y0 - next_)));
    }
    const std::size_t row_bytes = static_cast<std::size_t>(width_) * channels_;
    if (y0 > next_) scratch_.resize(row_bytes);
    while (next_ < y1) {
      JSAMPROW row = next_ < y0 ? scratch_.data() : out + static_cast<std::size_t>(next_ - y0) * row_bytes;
      if (jpeg_read_scanlines(&cinfo_, &row, 1) != 1 || error_.truncated) {
        *why = "premature end of JPEG data";
        next_ = height_ + 1;
        return false;
      }
      ++next_;
    }
    return true;
  }

  File file_;
  std::string path_;
  jpeg_decompress_struct cinfo_{};
  JpegError error_{};
  bool created_ = false;
};

// ---------------------------------------------------------------------------
// PNG.

struct PngError {
  char message[256];
};

extern "C" void PngErrorFn(png_structp png, png_const_charp msg) {
  PngError* e = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(e->message, sizeof e->message, "%s", msg);
  png_longjmp(png, 1);
}
extern "C" void PngWarningFn(png_structp, png_const_charp) {}

class PngStream final : public RowDecoder {
 public:
  PngStream(File file, std::string path) : file_(std::move(file)), path_(std::move(path)) {}
  ~PngStream() override { Destroy(); }

  bool Start(bool* usable, std::string* why) override {
    *usable = true;
    Destroy();
    png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error_, PngErrorFn, PngWarningFn);
    if (!png_) {
      *why = "out of memory";
      return false;
    }
    info_ = png_create_info_struct(png_);
    if (!info_) {
      *why = "out of memory";
      return false;
    }
    if (setjmp(png_jmpbuf(png_))) {
      *why = error_.message;
      return false;
    }
    std::rewind(file_.get());
    png_init_io(png_, file_.get());
    png_set_user_limits(png_, 0x7fffffff, 0x7fffffff);
    png_read_info(png_, info_);
    if (png_get_interlace_type(png_, info_) != PNG_INTERLACE_NONE) {
      *usable = false;  // Adam7 needs the whole image: OpenImageIO's
      return false;
    }
    png_set_expand(png_);  // palette -> RGB, grey < 8 bits -> 8, tRNS -> alpha
    if (png_get_bit_depth(png_, info_) == 16) png_set_swap(png_);  // native order (x86: little)
    png_read_update_info(png_, info_);
    width_ = static_cast<int>(png_get_image_width(png_, info_));
    height_ = static_cast<int>(png_get_image_height(png_, info_));
    channels_ = png_get_channels(png_, info_);
    depth_ = png_get_bit_depth(png_, info_);
    next_ = 0;
    return true;
  }

  int depth() const { return depth_; }

 private:
  bool Decode(int y0, int y1, unsigned char* out, std::string* why) override {
    const std::size_t row_bytes = static_cast<std::size_t>(width_) * channels_ * (depth_ / 8);
    if (y0 > next_) scratch_.resize(row_bytes);
    if (setjmp(png_jmpbuf(png_))) {
      *why = error_.message;
      next_ = height_ + 1;
      return false;
    }
    while (next_ < y1) {
      png_bytep row = next_ < y0 ? scratch_.data() : out + static_cast<std::size_t>(next_ - y0) * row_bytes;
      png_read_row(png_, row, nullptr);
      ++next_;
    }
    return true;
  }

  void Destroy() {
    if (png_) png_destroy_read_struct(&png_, info_ ? &info_ : nullptr, nullptr);
    png_ = nullptr;
    info_ = nullptr;
  }

  File file_;
  std::string path_;
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
  PngError error_{};
  int depth_ = 8;
};

}  // namespace

const unsigned char kJpeg[] = {0xFF, 0xD8, 0xFF};
const unsigned char kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};

bool StreamPixels::Claims(const std::string& path) {
  File file(std::fopen(path.c_str(), "rb"));
  return file && (StartsWith(file.get(), kJpeg, sizeof kJpeg) || StartsWith(file.get(), kPng, sizeof kPng));
}

std::unique_ptr<StreamPixels> StreamPixels::Open(const std::string& path,
                                                 detail::OiioImageInfo* info) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) return nullptr;
  std::string why;
  bool usable = true;
  if (StartsWith(file.get(), kJpeg, sizeof kJpeg)) {
    auto s = std::make_unique<JpegStream>(std::move(file), path);
    if (!s->Start(&usable, &why)) {
      if (!usable) return nullptr;
      throw InputError(Quote(path) + ": corrupt or truncated JPEG file (" + why + ")");
    }
    info->format = "jpeg";
    info->width = s->width();
    info->height = s->height();
    info->channels = s->channels();
    info->type = detail::OiioType::kUInt8;
    info->type_name = "uint8";
    return s;
  }
  if (StartsWith(file.get(), kPng, sizeof kPng)) {
    auto s = std::make_unique<PngStream>(std::move(file), path);
    if (!s->Start(&usable, &why)) {
      if (!usable) return nullptr;
      throw InputError(Quote(path) + ": corrupt or truncated PNG file (" + why + ")");
    }
    info->format = "png";
    info->width = s->width();
    info->height = s->height();
    info->channels = s->channels();
    info->type = s->depth() == 16 ? detail::OiioType::kUInt16 : detail::OiioType::kUInt8;
    info->type_name = s->depth() == 16 ? "uint16" : "uint8";
    return s;
  }
  return nullptr;
}

}  // namespace planet::internal
