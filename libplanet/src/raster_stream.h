// libplanet, private: JPEG and PNG files decoded row by row (raster.cc).
//
// World images come as JPEG and PNG (Blue Marble, Natural Earth). Their
// rows decode in order only, so OpenImageIO's reader decoded one again
// from the top for every band read out of order, and loading OpenImageIO
// costs 0.45 s. A StreamPixels decodes the file itself with libjpeg-turbo
// or libpng, band by band into the block cache: rows come in order, rows
// the decoder has passed start it again from the top (a JPEG skips up to
// them without colour conversion or IDCT).
#pragma once

#include <memory>
#include <string>

#include "oiio_module.h"

namespace planet::internal {

class StreamPixels {
 public:
  /// The file at `path` when it starts as a JPEG or a PNG this reader
  /// takes: 8-bit grey or colour JPEGs (not CMYK); PNGs of any colour type
  /// and depth, not interlaced (palettes and grey below 8 bits expand to 8
  /// bits, a tRNS chunk to alpha, 16 bits stay 16). Fills `*info` as
  /// OpenImageIO would ("jpeg", "png"). Null for any other file (OpenImageIO
  /// reads it). Throws InputError naming the file when its header is
  /// corrupt or truncated.
  static std::unique_ptr<StreamPixels> Open(const std::string& path, detail::OiioImageInfo* info);
  /// Whether `path` starts as a JPEG or a PNG (whether or not Open takes it).
  static bool Claims(const std::string& path);
  virtual ~StreamPixels() = default;

  /// Decodes rows [y0, y1) (all columns, samples as the file holds them,
  /// 16-bit ones in native byte order, channel-interleaved) into `out`.
  /// Returns false with `*why` for a corrupt or truncated file.
  virtual bool ReadRows(int y0, int y1, unsigned char* out, std::string* why) = 0;
  /// The next row the decoder gives without starting again.
  virtual int next_row() const = 0;
};

}  // namespace planet::internal
