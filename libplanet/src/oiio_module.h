// The boundary between libplanet and OpenImageIO. Private to the library.
//
// OpenImageIO on Debian 12 drags in about 260 shared libraries (OpenCV,
// GDAL, FFmpeg, DCMTK, OpenVDB, ...): loading them costs about 0.45 s at
// every process start, which made every `planet-tile query` and every test
// process pay for image reading it never did. So OpenImageIO is linked only
// into a small module, planet_oiio.so (oiio_module.cc), that libplanet loads
// with dlopen the first time it reads or writes an image file through
// OpenImageIO (Oiio() below). The module holds no state of its own; the
// table of functions below is all it exports, through one C symbol,
// `planet_oiio_api` (kOiioApiSymbol).
//
// Where the module is looked for, in order (the first that loads and has
// this header's interface version wins):
//   1. $PLANET_OIIO_MODULE, if set (then only there);
//   2. the build tree's planet_oiio.so (an absolute path compiled in);
//   3. <directory of the running executable>/<bindir-to-libdir>/libplanet/
//      planet_oiio.so (an installed, possibly relocated, planet-tile);
//   4. <CMAKE_INSTALL_FULL_LIBDIR>/libplanet/planet_oiio.so.
#pragma once

#include <cstddef>
#include <string>

namespace planet::detail {

/// The interface's version: the module and the library must agree on it
/// (it changes with this header; see libplanet/CMakeLists.txt).
#ifndef PLANET_OIIO_ABI
#error "PLANET_OIIO_ABI is set by libplanet/CMakeLists.txt"
#endif
inline constexpr unsigned long long kOiioAbi = PLANET_OIIO_ABI;
inline constexpr const char* kOiioApiSymbol = "planet_oiio_api";

/// Sample types as a file stores them (OpenImageIO's basetype).
enum class OiioType { kOther, kUInt8, kUInt16, kInt16, kFloat32, kFloat64 };

/// What OpenImageIO reports of an image file's first subimage.
struct OiioImageInfo {
  std::string format;     ///< OpenImageIO's format name ("tiff", "jpeg", ...)
  int width = 0;          ///< pixels
  int height = 0;         ///< pixels
  int channels = 0;
  OiioType type = OiioType::kOther;
  std::string type_name;  ///< OpenImageIO's name of the sample type ("uint8", "int32", ...)
  bool mixed_types = false;  ///< channels of different sample types
  int tile_width = 0;     ///< 0: not tiled
  int tile_height = 0;
  int tile_depth = 0;
};

/// An image file open for reading (opaque; made and freed by the module).
struct OiioReader;
/// An image file open for writing (opaque; made and freed by the module).
struct OiioWriter;

/// How an image file is written.
struct OiioWriteSpec {
  int width = 0, height = 0, channels = 0;
  bool float32 = false;       ///< float32 samples, else uint8
  int alpha_channel = -1;     ///< the channel that is alpha, -1: none
  const char* compression = nullptr;  ///< OpenImageIO's "compression" attribute, or none
  int png_compression = -1;   ///< "png:compressionLevel" 0..9, -1: OpenImageIO's default
};

/// The module's functions. Every function reports failure by returning
/// false or null and setting `*why` to OpenImageIO's message (possibly
/// empty); none throws.
struct OiioApi {
  unsigned long long abi;  ///< kOiioAbi of the module's build
  /// Opens `path` with the reader for `format` ("tiff"), or with whichever
  /// reader recognises it when `format` is null; fills `*info`.
  OiioReader* (*open)(const char* path, const char* format, OiioImageInfo* info, std::string* why);
  /// Reads pixels [x0, x1) x [y0, y1), channels [0, channels), in the file's
  /// own sample type, interleaved, into `out`: whole tiles when `tiles`,
  /// else whole rows (x0, x1 ignored).
  bool (*read)(OiioReader* r, bool tiles, int x0, int x1, int y0, int y1, int channels, void* out,
               std::string* why);
  void (*close)(OiioReader* r);
  /// Creates `path` as an image of `format` ("png", "tiff").
  OiioWriter* (*create)(const char* path, const char* format, const OiioWriteSpec* spec,
                        std::string* why);
  /// Writes rows [y0, y1) (in order), samples as the spec says.
  bool (*write_rows)(OiioWriter* w, int y0, int y1, const void* data, std::string* why);
  /// Closes the file (finishing it when `finish`) and frees `w`; false when
  /// finishing failed.
  bool (*finish)(OiioWriter* w, bool finish, std::string* why);
};

/// The module's functions, loaded on first use (thread-safe). Throws
/// std::runtime_error naming every place tried when no usable module is
/// found.
const OiioApi& Oiio();

}  // namespace planet::detail
