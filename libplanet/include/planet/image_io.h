// libplanet: encoding resampled values into image files.
//
// Resampled values are float (elevation in its units; imagery in linear
// light, NaN where there is no data). These helpers turn them into the bytes
// and files the outputs use, and write files atomically (a temporary file in
// the same directory, renamed into place), so that an interrupted write never
// leaves a file that looks complete.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace planet {

/// Linear-light value in [0, 1] to an 8-bit sRGB code, rounded to the nearest
/// code in sRGB space (exact: a search among the 255 decision levels).
std::uint8_t LinearToSrgb8(float linear);

/// Imagery: `pixels` pixels of `channels` floats (grey, grey+alpha, RGB,
/// RGBA; colour in linear light, alpha in [0, 1], NaN = no data) to RGBA8,
/// colour sRGB-encoded (or, when `srgb` is false, scaled linearly by 255),
/// no data transparent black.
std::vector<std::uint8_t> EncodeRgba8(std::span<const float> values, int channels, bool srgb);
/// EncodeRgba8 into out[0 .. 4 * pixels) (caller's memory, so that buffers
/// can be reused).
void EncodeRgba8(std::span<const float> values, int channels, bool srgb, std::uint8_t* out);

/// EncodeRgba8 without alpha, into out[0 .. 3 * pixels): for outputs that
/// are opaque throughout (a global input without alpha or no data).
/// `channels` 1 (grey, repeated) or 3; no data gives black.
void EncodeRgb8(std::span<const float> values, int channels, bool srgb, std::uint8_t* out);

/// The value EncodeRgba8 stores as 8-bit code `code`: linear light
/// SrgbToLinear(code / 255) when `srgb`, else code / 255. EncodeRgba8 of
/// that value gives `code` back (tested for every code).
float Rgba8CodeValue(std::uint8_t code, bool srgb);

/// Rounds imagery of 1 or 3 channels (grey, RGB: no alpha) in place to what
/// EncodeRgba8 stores: each colour the value of its 8-bit code
/// (Rgba8CodeValue), a pixel whose first channel is NaN (no data) NaN in
/// every channel. Decoding the encoded pixels (a stored code k as
/// Rgba8CodeValue(k), alpha 0 as no data) then gives these values exactly;
/// builds round imagery interiors so before they feed coarser levels.
/// When `rgba` is not null it gets the pixels' RGBA8 codes, as EncodeRgba8
/// of the rounded values writes them (4 bytes a pixel). Throws
/// std::invalid_argument for 2 or 4 channels: with alpha, a transparent
/// pixel and no data are stored alike.
void RoundToRgba8Codes(std::span<float> values, int channels, bool srgb,
                       std::uint8_t* rgba = nullptr);

/// Writes `width` x `height` float32 samples of `channels` channels to a TIFF
/// (NaN kept as the no-data value), atomically. Throws std::runtime_error
/// naming the path on failure.
void WriteFloatTiff(const std::string& path, int width, int height, int channels,
                    std::span<const float> values);

/// Writes 8-bit pixels (`channels` 1..4) to an uncompressed TIFF, atomically.
void WriteTiff8(const std::string& path, int width, int height, int channels,
                std::span<const std::uint8_t> pixels);

/// Writes 8-bit pixels (`channels` 1..4) to a PNG at zlib level
/// `compression` (0..9), atomically. Throws std::runtime_error on failure.
void WritePng8(const std::string& path, int width, int height, int channels,
               std::span<const std::uint8_t> pixels, int compression = 6);

/// Writes an image row band by row band (so that no whole image need be in
/// memory), to a temporary file that Commit() renames into place; destroyed
/// without Commit(), it removes the temporary file. TIFFs are uncompressed,
/// in strips of 32 rows (bands that are whole strips are written without a
/// copy), alpha unassociated (colour not premultiplied); PNGs use zlib
/// level 1.
class ImageWriter {
 public:
  enum class Sample { kUInt8, kFloat32 };
  /// Starts `path` (format from its extension: .tif, .png) of width x height
  /// pixels, `channels` channels of `sample`. Throws std::runtime_error.
  ImageWriter(const std::string& path, int width, int height, int channels, Sample sample);
  ~ImageWriter();
  ImageWriter(const ImageWriter&) = delete;
  ImageWriter& operator=(const ImageWriter&) = delete;

  /// Writes rows [y0, y1) from `data` (interleaved, rows top to bottom);
  /// bands must come in order (y0 = the previous call's y1). Not
  /// thread-safe. Throws std::runtime_error.
  void WriteRows(int y0, int y1, const void* data);
  /// Finishes the file and renames it into place. Throws std::runtime_error.
  void Commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes `bytes` to `path` atomically. Throws std::runtime_error on failure.
void WriteFileAtomically(const std::string& path, std::span<const std::uint8_t> bytes);

}  // namespace planet
