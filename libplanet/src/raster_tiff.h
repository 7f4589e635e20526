// libplanet, private: libtiff's side of RasterSource (raster.cc). A TIFF
// that libtiff can read without conversion is read without OpenImageIO:
// its pixels mapped in place when uncompressed (MappedPixels), else decoded
// by libtiff into blocks on many threads at once (TiffPixels); ProbeTiff
// says which, and what the file is. Included by raster.cc only.
#pragma once

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "oiio_module.h"
#include "planet/raster.h"

namespace planet::internal {

// Side limits: 2^22 pixels a side and 2^41 pixels in all (a 1 arc-second
// global raster is 1296000 x 648000 = 8.4e11 pixels).
inline constexpr long long kMaxSide = 1LL << 22;
inline constexpr long long kMaxPixels = 1LL << 41;

// The side of a raster's cache blocks: 256 pixels, or the file's tile size
// where that is larger, square and a power of two, so that one block is
// whole tiles (a power of two always, so that pixel -> block is a shift).
inline int BlockSizeFor(bool tiled, int tile_width, int tile_height) {
  if (tiled && tile_width == tile_height && tile_width > 256 &&
      std::has_single_bit(static_cast<unsigned>(tile_width))) {
    return tile_width;
  }
  return 256;
}

// A TIFF open in libtiff, its error messages kept rather than printed (the
// last one in `error`; the handle keeps the string's address, so a TiffFile
// never moves).
struct TiffFile {
  struct Closer {
    void operator()(TIFF* t) const { TIFFClose(t); }
  };
  std::unique_ptr<TIFF, Closer> tif;
  std::string error;
};

inline int KeepTiffError(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  char text[512];
  std::vsnprintf(text, sizeof text, fmt, ap);
  auto* error = static_cast<std::string*>(user);
  *error = module && *module ? std::string(module) + ": " + text : std::string(text);
  return 1;  // handled: not passed on to the global handler
}
inline int IgnoreTiffWarning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

// `path` open in libtiff (without libtiff's own mapping of the file); null
// where libtiff cannot read its directory.
inline std::unique_ptr<TiffFile> OpenTiff(const std::string& path) {
  detail::SilenceLibtiff();
  auto f = std::make_unique<TiffFile>();
  TIFFOpenOptions* options = TIFFOpenOptionsAlloc();
  if (!options) return nullptr;
  TIFFOpenOptionsSetErrorHandlerExtR(options, &KeepTiffError, &f->error);
  TIFFOpenOptionsSetWarningHandlerExtR(options, &IgnoreTiffWarning, nullptr);
  f->tif.reset(TIFFOpenExt(path.c_str(), "rm", options));  // m: no libtiff map
  TIFFOpenOptionsFree(options);
  if (!f->tif) return nullptr;
  return f;
}

// Bytes of one sample of `type` as blocks hold it.
inline std::size_t StoredSampleBytes(SampleType type) {
  return type == SampleType::kUInt8 ? 1 : type == SampleType::kFloat32 ? 4 : 2;
}

// Whether `t`'s pixels are one plane of interleaved channels of spec's
// sample type and size, grey (+ alpha) or RGB (+ alpha): the layouts that
// blocks hold as they are, whatever the compression.
inline bool PlainLayout(TIFF* t, const RasterSpec& spec) {
  std::uint16_t planar = PLANARCONFIG_CONTIG, bits = 0, format = SAMPLEFORMAT_UINT, photometric = 0,
                spp = 0;
  std::uint32_t w = 0, h = 0;
  TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &planar);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &format);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetField(t, TIFFTAG_PHOTOMETRIC, &photometric);
  TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w);
  TIFFGetField(t, TIFFTAG_IMAGELENGTH, &h);
  if (spec.type == SampleType::kFloat64) return false;
  const std::size_t sample = StoredSampleBytes(spec.type);
  const std::uint16_t want_format = spec.type == SampleType::kFloat32 ? SAMPLEFORMAT_IEEEFP
                                    : spec.type == SampleType::kInt16 ? SAMPLEFORMAT_INT
                                                                      : SAMPLEFORMAT_UINT;
  const bool photometric_ok = (photometric == PHOTOMETRIC_MINISBLACK && spp <= 2) ||
                              (photometric == PHOTOMETRIC_RGB && spp >= 3);
  return (planar == PLANARCONFIG_CONTIG || spp == 1) && bits == 8 * sample && format == want_format &&
         photometric_ok && spp == spec.channels && static_cast<int>(w) == spec.width &&
         static_cast<int>(h) == spec.height;
}

// The pixels of an uncompressed TIFF, read in place: the file mapped into
// memory (so that blocks cost neither a copy nor fresh memory, whose first
// touch is slow), and where each block's pixels start.
class MappedPixels {
 public:
  ~MappedPixels() {
    if (base_) munmap(const_cast<unsigned char*>(base_), size_);
  }
  MappedPixels(const MappedPixels&) = delete;
  MappedPixels& operator=(const MappedPixels&) = delete;

  // The layout of `path` when its pixels can be read in place as blocks of
  // `block` pixels a side (uncompressed, one plane of interleaved channels
  // of spec's sample type in native byte order, minisblack or RGB, tiles of
  // block x block pixels or strips that follow each other in the file, all
  // inside it); null otherwise.
  static std::shared_ptr<const MappedPixels> Map(const std::string& path, const RasterSpec& spec,
                                                 int block) {
    if (spec.type == SampleType::kFloat64) return nullptr;
    const std::unique_ptr<TiffFile> f = OpenTiff(path);
    if (!f) return nullptr;
    return MapOpen(f->tif.get(), path, spec, block);
  }

  // Map, for `path` open in libtiff as `t`.
  static std::shared_ptr<const MappedPixels> MapOpen(TIFF* t, const std::string& path,
                                                     const RasterSpec& spec, int block) {
    std::uint16_t compression = 0, spp = 0;
    std::uint32_t w = 0, h = 0;
    TIFFGetFieldDefaulted(t, TIFFTAG_COMPRESSION, &compression);
    TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w);
    TIFFGetField(t, TIFFTAG_IMAGELENGTH, &h);
    const std::size_t sample = StoredSampleBytes(spec.type);
    if (compression != COMPRESSION_NONE || !PlainLayout(t, spec) ||
        (sample > 1 && TIFFIsByteSwapped(t))) {
      return nullptr;
    }
    std::shared_ptr<MappedPixels> m(new MappedPixels());
    m->pixel_ = sample * spp;
    struct stat st {};
    const int fd = ::open(path.c_str(), O_RDONLY);
    if (fd < 0) return nullptr;
    if (fstat(fd, &st) != 0 || st.st_size <= 0) {
      ::close(fd);
      return nullptr;
    }
    const std::uint64_t file_size = static_cast<std::uint64_t>(st.st_size);
    std::uint64_t* offsets = nullptr;
    std::uint64_t* counts = nullptr;
    if (TIFFIsTiled(t)) {
      std::uint32_t tw = 0, th = 0;
      TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw);
      TIFFGetField(t, TIFFTAG_TILELENGTH, &th);
      if (static_cast<int>(tw) != block || static_cast<int>(th) != block ||
          !TIFFGetField(t, TIFFTAG_TILEOFFSETS, &offsets) ||
          !TIFFGetField(t, TIFFTAG_TILEBYTECOUNTS, &counts)) {
        ::close(fd);
        return nullptr;
      }
      m->tiled_ = true;
      m->row_bytes_ = tw * m->pixel_;
      m->tiles_across_ = (w + tw - 1) / tw;
      const std::uint64_t tile_bytes = static_cast<std::uint64_t>(m->row_bytes_) * th;
      const std::uint32_t n = TIFFNumberOfTiles(t);
      m->offsets_.assign(offsets, offsets + n);
      for (std::uint32_t k = 0; k < n; ++k) {
        if (counts[k] < tile_bytes || offsets[k] == 0 || offsets[k] + tile_bytes > file_size) {
          ::close(fd);
          return nullptr;
        }
      }
    } else {
      std::uint32_t rows = 0;
      TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rows);
      rows = std::min(rows, h);
      if (rows == 0 || !TIFFGetField(t, TIFFTAG_STRIPOFFSETS, &offsets) ||
          !TIFFGetField(t, TIFFTAG_STRIPBYTECOUNTS, &counts)) {
        ::close(fd);
        return nullptr;
      }
      // Every strip right after the one before: the image is one array.
      m->row_bytes_ = static_cast<std::size_t>(w) * m->pixel_;
      const std::uint32_t n = TIFFNumberOfStrips(t);
      const std::uint64_t strip_bytes = static_cast<std::uint64_t>(m->row_bytes_) * rows;
      m->origin_ = offsets[0];
      for (std::uint32_t k = 0; k < n; ++k) {
        const std::uint64_t rows_here = std::min<std::uint64_t>(rows, h - std::uint64_t{k} * rows);
        if (offsets[k] != m->origin_ + k * strip_bytes || counts[k] < rows_here * m->row_bytes_) {
          ::close(fd);
          return nullptr;
        }
      }
      if (m->origin_ == 0 || m->origin_ + static_cast<std::uint64_t>(m->row_bytes_) * h > file_size) {
        ::close(fd);
        return nullptr;
      }
    }
    void* base = mmap(nullptr, file_size, PROT_READ, MAP_PRIVATE, fd, 0);
    ::close(fd);
    if (base == MAP_FAILED) return nullptr;
    m->base_ = static_cast<const unsigned char*>(base);
    m->size_ = file_size;
    return m;
  }

 public:
  bool tiled() const { return tiled_; }
  // Bytes from one row of a block to the next.
  std::size_t row_bytes() const { return row_bytes_; }
  // Where block (bx, by) of a tiled file starts, and its bytes.
  std::uint64_t TileOffset(int bx, int by) const {
    return offsets_[static_cast<std::size_t>(by) * tiles_across_ + bx];
  }
  // Where pixel (x, y) of a striped file is.
  std::uint64_t PixelOffset(int x, int y) const {
    return origin_ + static_cast<std::uint64_t>(y) * row_bytes_ + static_cast<std::uint64_t>(x) * pixel_;
  }
  const unsigned char* At(std::uint64_t offset) const { return base_ + offset; }
  // Asks the kernel to read [offset, offset + n) in now (one read ahead of
  // the first touches, where the file is not in the page cache yet).
  void Prefetch(std::uint64_t offset, std::uint64_t n) const {
    const std::uint64_t page = static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
    const std::uint64_t start = offset / page * page, end = std::min<std::uint64_t>(size_, offset + n);
    if (end > start) madvise(const_cast<unsigned char*>(base_) + start, end - start, MADV_WILLNEED);
  }
  // Drops the pages wholly inside [offset, offset + n) from this process
  // (they stay in the page cache: a later read maps them again).
  void Release(std::uint64_t offset, std::uint64_t n) const {
    const std::uint64_t page = static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
    const std::uint64_t start = (offset + page - 1) / page * page, end = (offset + n) / page * page;
    if (end > start) madvise(const_cast<unsigned char*>(base_) + start, end - start, MADV_DONTNEED);
  }

 private:
  MappedPixels() = default;
  const unsigned char* base_ = nullptr;
  std::size_t size_ = 0;
  bool tiled_ = false;
  std::size_t pixel_ = 0, row_bytes_ = 0;
  std::uint32_t tiles_across_ = 0;
  std::vector<std::uint64_t> offsets_;
  std::uint64_t origin_ = 0;
};

// Keeps a range of a MappedPixels mapped while blocks use it; releases its
// pages when the last goes (a range never given a map releases nothing).
struct MappedRange {
  std::shared_ptr<const MappedPixels> map;
  std::uint64_t offset = 0, bytes = 0;
  ~MappedRange() {
    if (map) map->Release(offset, bytes);
  }
};

// The pixels of a TIFF that libtiff decodes (compressed, or laid out so
// that Map cannot read it in place): strips or tiles decoded into blocks,
// by many threads at once, each with a libtiff handle of its own (one
// handle is not safe to share), without OpenImageIO.
class TiffPixels {
 public:
  // When libtiff can decode `file` (open on `path`) into blocks of `spec`:
  // PlainLayout, any compression libtiff has a codec for (not old-style
  // JPEG), sane strip or tile sizes. Null otherwise.
  static std::unique_ptr<TiffPixels> Make(std::unique_ptr<TiffFile> file, const std::string& path,
                                          const RasterSpec& spec) {
    TIFF* t = file->tif.get();
    std::uint16_t compression = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(t, TIFFTAG_COMPRESSION, &compression);
    if (compression == COMPRESSION_OJPEG || !TIFFIsCODECConfigured(compression) ||
        !PlainLayout(t, spec)) {
      return nullptr;
    }
    std::unique_ptr<TiffPixels> p(new TiffPixels());
    p->path_ = path;
    p->width_ = spec.width;
    p->height_ = spec.height;
    p->pixel_ = StoredSampleBytes(spec.type) * static_cast<std::size_t>(spec.channels);
    p->tiled_ = TIFFIsTiled(t);
    if (p->tiled_) {
      TIFFGetField(t, TIFFTAG_TILEWIDTH, &p->tile_width_);
      TIFFGetField(t, TIFFTAG_TILELENGTH, &p->tile_height_);
      if (p->tile_width_ < 1 || p->tile_height_ < 1 ||
          std::uint64_t{p->tile_width_} * p->tile_height_ * p->pixel_ > kMaxPieceBytes ||
          static_cast<std::uint64_t>(TIFFTileSize64(t)) !=
              std::uint64_t{p->tile_width_} * p->tile_height_ * p->pixel_) {
        return nullptr;
      }
    } else {
      std::uint32_t rows = 0;
      TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rows);
      p->tile_width_ = static_cast<std::uint32_t>(spec.width);
      p->tile_height_ = std::min<std::uint32_t>(rows, static_cast<std::uint32_t>(spec.height));
      if (p->tile_height_ < 1 ||
          std::uint64_t{p->tile_height_} * static_cast<std::uint64_t>(spec.width) * p->pixel_ >
              kMaxPieceBytes ||
          static_cast<std::uint64_t>(TIFFScanlineSize64(t)) !=
              static_cast<std::uint64_t>(spec.width) * p->pixel_) {
        return nullptr;
      }
    }
    p->idle_.push_back(std::move(file));
    return p;
  }

  // Decodes pixels [x0, x1) x [y0, y1) into `out` (rows of x1 - x0 pixels,
  // no padding); false with libtiff's complaint in `why` where the file's
  // data cannot be decoded. Whole strips or tiles inside the region are
  // decoded straight into `out`; the others through a scratch buffer.
  bool Read(int x0, int x1, int y0, int y1, unsigned char* out, std::string* why) {
    std::unique_ptr<TiffFile> f = Acquire();
    if (!f) {
      *why = "libtiff cannot open it again";
      return false;
    }
    TIFF* t = f->tif.get();
    const std::size_t out_row = static_cast<std::size_t>(x1 - x0) * pixel_;
    const std::size_t piece_row = static_cast<std::size_t>(tile_width_) * pixel_;
    std::vector<unsigned char> scratch;
    bool ok = true;
    const int tw = static_cast<int>(tile_width_), th = static_cast<int>(tile_height_);
    for (int py = y0 / th * th; ok && py < y1; py += th) {
      for (int px = x0 / tw * tw; ok && px < x1; px += tw) {
        // The piece (tile or strip) at (px, py), its rows in the file, and
        // the part of it in the region.
        const int rows = tiled_ ? th : std::min(th, height_ - py);
        const int cx0 = std::max(x0, px), cx1 = std::min(x1, px + tw);
        const int cy0 = std::max(y0, py), cy1 = std::min(y1, py + rows);
        const bool whole = cx0 == px && cx1 == px + tw && cy0 == py && cy1 == py + rows &&
                           out_row == piece_row;
        const auto bytes = static_cast<tmsize_t>(piece_row * static_cast<std::size_t>(rows));
        // (A piece that starts above y0 is never whole: out + its offset
        // is only formed for whole pieces.)
        unsigned char* dst = nullptr;
        if (whole) {
          dst = out + static_cast<std::size_t>(py - y0) * out_row;
        } else {
          scratch.resize(static_cast<std::size_t>(bytes));
          dst = scratch.data();
        }
        const std::uint32_t piece =
            tiled_ ? TIFFComputeTile(t, static_cast<std::uint32_t>(px), static_cast<std::uint32_t>(py), 0, 0)
                   : static_cast<std::uint32_t>(py / th);
        const tmsize_t got = tiled_ ? TIFFReadEncodedTile(t, piece, dst, bytes)
                                    : TIFFReadEncodedStrip(t, piece, dst, bytes);
        if (got != bytes) {
          *why = (tiled_ ? "tile " : "strip ") + std::to_string(piece) + ": " +
                 (f->error.empty() ? "libtiff cannot decode it" : f->error);
          ok = false;
          break;
        }
        if (whole) continue;
        for (int y = cy0; y < cy1; ++y) {
          std::memcpy(out + static_cast<std::size_t>(y - y0) * out_row +
                          static_cast<std::size_t>(cx0 - x0) * pixel_,
                      scratch.data() + static_cast<std::size_t>(y - py) * piece_row +
                          static_cast<std::size_t>(cx0 - px) * pixel_,
                      static_cast<std::size_t>(cx1 - cx0) * pixel_);
        }
      }
    }
    if (!ok) return false;  // the handle is dropped: its state is not to be trusted
    Release(std::move(f));
    return true;
  }

 private:
  TiffPixels() = default;

  // An idle handle, or a fresh one; null if the file cannot be opened.
  std::unique_ptr<TiffFile> Acquire() {
    {
      std::lock_guard lock(mutex_);
      if (!idle_.empty()) {
        std::unique_ptr<TiffFile> f = std::move(idle_.back());
        idle_.pop_back();
        return f;
      }
    }
    return OpenTiff(path_);
  }
  // Keeps `f` for the next read (up to kIdle handles; the others close).
  void Release(std::unique_ptr<TiffFile> f) {
    f->error.clear();
    std::lock_guard lock(mutex_);
    if (idle_.size() < kIdle) idle_.push_back(std::move(f));
  }

  // The largest strip or tile decoded whole (bigger ones, of files written
  // as one strip, say, are read through OpenImageIO, which reads their
  // scanlines in turn).
  static constexpr std::uint64_t kMaxPieceBytes = std::uint64_t{64} << 20;

  // Handles kept open between reads: one per thread that reads at once, up
  // to 4 (a mosaic keeps many sources open; each costs its handles' files).
  static constexpr std::size_t kIdle = 4;

  std::string path_;
  int width_ = 0, height_ = 0;
  std::size_t pixel_ = 0;  // bytes
  bool tiled_ = false;
  // Tiles: their size; strips: the image width and the rows per strip.
  std::uint32_t tile_width_ = 0, tile_height_ = 0;
  std::mutex mutex_;
  std::vector<std::unique_ptr<TiffFile>> idle_;
};

// What libtiff alone makes of a TIFF: its description (as OpenImageIO
// would report it) and either its pixels mapped in place (uncompressed) or
// a decoder for them, so that OpenImageIO need not be loaded at all (its
// module costs 0.45 s of libraries). Both null where libtiff cannot read
// the file that way (damaged, or a layout or type it would have to
// convert): OpenImageIO opens it then.
struct TiffProbe {
  std::shared_ptr<const MappedPixels> mapped;
  std::unique_ptr<TiffPixels> decoded;
};
inline TiffProbe ProbeTiff(const std::string& path, detail::OiioImageInfo* info) {
  TiffProbe probe;
  std::unique_ptr<TiffFile> f = OpenTiff(path);
  if (!f) return probe;
  TIFF* t = f->tif.get();
  std::uint16_t bits = 0, format = SAMPLEFORMAT_UINT, spp = 0;
  std::uint32_t w = 0, h = 0, tw = 0, th = 0;
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &format);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w);
  TIFFGetField(t, TIFFTAG_IMAGELENGTH, &h);
  const bool tiled = TIFFIsTiled(t);
  if (tiled) {
    TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw);
    TIFFGetField(t, TIFFTAG_TILELENGTH, &th);
  }
  detail::OiioType type = detail::OiioType::kOther;
  if (bits == 8 && format == SAMPLEFORMAT_UINT) type = detail::OiioType::kUInt8;
  if (bits == 16 && format == SAMPLEFORMAT_UINT) type = detail::OiioType::kUInt16;
  if (bits == 16 && format == SAMPLEFORMAT_INT) type = detail::OiioType::kInt16;
  if (bits == 32 && format == SAMPLEFORMAT_IEEEFP) type = detail::OiioType::kFloat32;
  if (type == detail::OiioType::kOther || spp < 1 || spp > 4 || w < 1 || h < 1 ||
      w > static_cast<std::uint32_t>(kMaxSide) || h > static_cast<std::uint32_t>(kMaxSide)) {
    return probe;
  }
  RasterSpec spec;
  spec.width = static_cast<int>(w);
  spec.height = static_cast<int>(h);
  spec.channels = spp;
  spec.type = type == detail::OiioType::kUInt8    ? SampleType::kUInt8
              : type == detail::OiioType::kUInt16 ? SampleType::kUInt16
              : type == detail::OiioType::kInt16  ? SampleType::kInt16
                                                  : SampleType::kFloat32;
  const int block = BlockSizeFor(tiled, static_cast<int>(tw), static_cast<int>(th));
  probe.mapped = MappedPixels::MapOpen(t, path, spec, block);
  if (!probe.mapped) {
    probe.decoded = TiffPixels::Make(std::move(f), path, spec);
    if (!probe.decoded) return probe;
  }
  info->format = "tiff";
  info->width = spec.width;
  info->height = spec.height;
  info->channels = spec.channels;
  info->type = type;
  info->type_name = SampleTypeName(spec.type);
  info->mixed_types = false;
  info->tile_width = tiled ? static_cast<int>(tw) : 0;
  info->tile_height = tiled ? static_cast<int>(th) : 0;
  info->tile_depth = tiled ? 1 : 0;
  return probe;
}

}  // namespace planet::internal
