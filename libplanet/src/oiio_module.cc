// planet_oiio.so: libplanet's only use of OpenImageIO, loaded on demand
// (see oiio_module.h for why and how).
#include <OpenImageIO/imageio.h>

#include <exception>
#include <memory>

#include "oiio_module.h"

namespace planet::detail {

struct OiioReader {
  std::unique_ptr<OIIO::ImageInput> input;
  OIIO::TypeDesc type;
};

struct OiioWriter {
  std::unique_ptr<OIIO::ImageOutput> output;
  OIIO::TypeDesc type;
};

namespace {

OiioType TypeOf(const OIIO::TypeDesc& t) {
  switch (t.basetype) {
    case OIIO::TypeDesc::UINT8: return OiioType::kUInt8;
    case OIIO::TypeDesc::UINT16: return OiioType::kUInt16;
    case OIIO::TypeDesc::INT16: return OiioType::kInt16;
    case OIIO::TypeDesc::FLOAT: return OiioType::kFloat32;
    case OIIO::TypeDesc::DOUBLE: return OiioType::kFloat64;
    default: return OiioType::kOther;
  }
}

// OpenImageIO's pending global error message (cleared by reading it).
std::string GlobalError() { return OIIO::geterror(); }

OiioReader* Open(const char* path, const char* format, OiioImageInfo* info, std::string* why) try {
  auto r = std::make_unique<OiioReader>();
  // Colour as the file has it: OpenImageIO would otherwise premultiply the
  // colour of PNGs (and other files with unassociated alpha) by alpha, and
  // libplanet premultiplies once more when it decodes (raster.h).
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  if (format) {
    r->input = OIIO::ImageInput::create(format);
    OIIO::ImageSpec opened;
    if (r->input && !r->input->open(path, opened, config)) {
      *why = r->input->geterror();
      return nullptr;
    }
  } else {
    r->input = OIIO::ImageInput::open(path, &config);
  }
  if (!r->input) {
    *why = GlobalError();
    return nullptr;
  }
  const OIIO::ImageSpec& s = r->input->spec();
  info->format = r->input->format_name();
  info->width = s.width;
  info->height = s.height;
  info->channels = s.nchannels;
  info->type = TypeOf(s.format);
  info->type_name = s.format.c_str();
  info->mixed_types = false;
  for (const auto& f : s.channelformats) info->mixed_types = info->mixed_types || f != s.format;
  info->tile_width = s.tile_width;
  info->tile_height = s.tile_height;
  info->tile_depth = s.tile_depth;
  r->type = s.format;
  return r.release();
} catch (const std::exception& e) {
  *why = e.what();
  return nullptr;
}

bool Read(OiioReader* r, bool tiles, int x0, int x1, int y0, int y1, int channels, void* out,
          std::string* why) try {
  const bool ok = tiles ? r->input->read_tiles(0, 0, x0, x1, y0, y1, 0, 1, 0, channels, r->type, out)
                        : r->input->read_scanlines(0, 0, y0, y1, 0, 0, channels, r->type, out);
  if (!ok) *why = r->input->geterror();
  return ok;
} catch (const std::exception& e) {
  *why = e.what();
  return false;
}

void Close(OiioReader* r) { delete r; }

OiioWriter* Create(const char* path, const char* format, const OiioWriteSpec* spec,
                   std::string* why) try {
  auto w = std::make_unique<OiioWriter>();
  w->type = spec->float32 ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
  OIIO::ImageSpec s(spec->width, spec->height, spec->channels, w->type);
  if (spec->compression) s.attribute("compression", spec->compression);
  if (spec->png_compression >= 0) s.attribute("png:compressionLevel", spec->png_compression);
  if (spec->alpha_channel >= 0) s.alpha_channel = spec->alpha_channel;
  w->output = OIIO::ImageOutput::create(format);
  if (!w->output) {
    *why = GlobalError();
    return nullptr;
  }
  if (!w->output->open(path, s)) {
    *why = w->output->geterror();
    return nullptr;
  }
  return w.release();
} catch (const std::exception& e) {
  *why = e.what();
  return nullptr;
}

bool WriteRows(OiioWriter* w, int y0, int y1, const void* data, std::string* why) try {
  const bool ok = w->output->write_scanlines(y0, y1, 0, w->type, data);
  if (!ok) *why = w->output->geterror();
  return ok;
} catch (const std::exception& e) {
  *why = e.what();
  return false;
}

bool Finish(OiioWriter* w, bool finish, std::string* why) {
  std::unique_ptr<OiioWriter> owned(w);
  try {
    const bool ok = w->output->close();
    if (!ok && finish) *why = w->output->geterror();
    return ok || !finish;
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
}

const OiioApi kApi{kOiioAbi, Open, Read, Close, Create, WriteRows, Finish};

}  // namespace
}  // namespace planet::detail

extern "C" __attribute__((visibility("default"))) const planet::detail::OiioApi* planet_oiio_api() {
  return &planet::detail::kApi;
}
