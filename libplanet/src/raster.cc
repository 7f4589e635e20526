#include "planet/raster.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdarg>
#include <bit>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <unordered_map>

#include "byte_lru.h"
#include "geotiff.h"
#include "raster_block.h"
#include "oiio_module.h"
#include "srgb.h"

namespace planet {
namespace {

std::string Quote(const std::string& path) { return "'" + path + "'"; }

// Side limits: 2^22 pixels a side and 2^41 pixels in all (a 1 arc-second
// global raster is 1296000 x 648000 = 8.4e11 pixels).
constexpr long long kMaxSide = 1LL << 22;
constexpr long long kMaxPixels = 1LL << 41;

// The message for a raster of `width` x `height` pixels that is refused.
template <typename Int>
std::string UnusableSize(const std::string& path, Int width, Int height) {
  return Quote(path) + ": unusable size " + std::to_string(width) + " x " +
         std::to_string(height) + " pixels (each side must be 1.." + std::to_string(kMaxSide) +
         ", at most " + std::to_string(kMaxPixels) + " pixels in all)";
}

// sRGB transfer function, decoded to linear light.
float SrgbToLinear(float c) { return static_cast<float>(detail::SrgbToLinear(c)); }

// The side of a raster's cache blocks: 256 pixels, or the file's tile size
// where that is larger, square and a power of two, so that one block is
// whole tiles (a power of two always, so that pixel -> block is a shift).
int BlockSizeFor(bool tiled, int tile_width, int tile_height) {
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

int KeepTiffError(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  char text[512];
  std::vsnprintf(text, sizeof text, fmt, ap);
  auto* error = static_cast<std::string*>(user);
  *error = module && *module ? std::string(module) + ": " + text : std::string(text);
  return 1;  // handled: not passed on to the global handler
}
int IgnoreTiffWarning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

// `path` open in libtiff (without libtiff's own mapping of the file); null
// where libtiff cannot read its directory.
std::unique_ptr<TiffFile> OpenTiff(const std::string& path) {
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
std::size_t StoredSampleBytes(SampleType type) {
  return type == SampleType::kUInt8 ? 1 : type == SampleType::kFloat32 ? 4 : 2;
}

// Whether `t`'s pixels are one plane of interleaved channels of spec's
// sample type and size, grey (+ alpha) or RGB (+ alpha): the layouts that
// blocks hold as they are, whatever the compression.
bool PlainLayout(TIFF* t, const RasterSpec& spec) {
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

// Memory for decoded blocks: slots of one size (a whole block's bytes) cut
// from chunks of 2 MiB or more that the kernel may back with huge pages,
// and reused once a block is dropped. A 4 KiB page's first touch costs
// ~10 us on a virtual machine (a 58 MB input decoded into fresh vectors
// took 14,000 faults and a zero-fill pass); a slot costs neither twice.
// Slots stay with the pool (at most the cache's peak) until it goes, which
// is when the source and its last block have.
class BlockPool : public std::enable_shared_from_this<BlockPool> {
 public:
  explicit BlockPool(std::size_t slot_bytes) : slot_(std::max<std::size_t>(64, (slot_bytes + 63) / 64 * 64)) {}
  ~BlockPool() {
    for (const auto& [p, n] : chunks_) munmap(p, n);
  }
  BlockPool(const BlockPool&) = delete;
  BlockPool& operator=(const BlockPool&) = delete;

  std::size_t slot_bytes() const { return slot_; }

  // A slot of slot_bytes() uninitialised bytes, given back to the pool when
  // the last copy of the pointer goes.
  std::shared_ptr<unsigned char> Take() {
    unsigned char* slot = nullptr;
    {
      std::lock_guard lock(mutex_);
      if (free_.empty()) Grow();
      slot = free_.back();
      free_.pop_back();
    }
    return std::shared_ptr<unsigned char>(slot, [pool = shared_from_this()](unsigned char* p) {
      std::lock_guard lock(pool->mutex_);
      pool->free_.push_back(p);
    });
  }

 private:
  void Grow() {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    const std::size_t bytes = std::max(kHuge, (slot_ + kHuge - 1) / kHuge * kHuge);
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only
    chunks_.emplace_back(p, bytes);
    for (std::size_t k = bytes / slot_; k-- > 0;) free_.push_back(static_cast<unsigned char*>(p) + k * slot_);
  }

  const std::size_t slot_;
  std::mutex mutex_;
  std::vector<unsigned char*> free_;
  std::vector<std::pair<void*, std::size_t>> chunks_;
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
TiffProbe ProbeTiff(const std::string& path, detail::OiioImageInfo* info) {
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

}  // namespace

const char* SampleTypeName(SampleType type) {
  switch (type) {
    case SampleType::kUInt8: return "uint8";
    case SampleType::kUInt16: return "uint16";
    case SampleType::kInt16: return "int16";
    case SampleType::kFloat32: return "float32";
    case SampleType::kFloat64: return "float64";
  }
  return "unknown";
}

Extent Extent::Parse(const std::string& text) {
  double v[4];
  std::size_t pos = 0;
  for (int i = 0; i < 4; ++i) {
    const std::size_t end = i < 3 ? text.find(',', pos) : text.size();
    if (end == std::string::npos) {
      throw std::invalid_argument("extent '" + text + "' is not four numbers W,S,E,N");
    }
    const std::string field = text.substr(pos, end - pos);
    char* stop = nullptr;
    v[i] = std::strtod(field.c_str(), &stop);
    if (field.empty() || stop != field.c_str() + field.size() || !std::isfinite(v[i])) {
      throw std::invalid_argument("extent '" + text + "': '" + field + "' is not a finite number");
    }
    pos = end + 1;
  }
  Extent e{v[0], v[1], v[2], v[3]};
  if (e.south < -90 || e.north > 90 || !(e.south < e.north)) {
    throw std::invalid_argument("extent '" + text +
                                "': latitudes must satisfy -90 <= south < north <= 90");
  }
  if (!(e.west < e.east) || e.east - e.west > 360) {
    throw std::invalid_argument("extent '" + text +
                                "': longitudes must satisfy west < east <= west + 360");
  }
  return e;
}

int GeoReference::PeriodColumns(int width) const {
  const double columns = 360.0 / lon_step;
  const double rounded = std::round(columns);
  if (std::fabs(columns - rounded) > 1e-6 * rounded || rounded > width) return 0;
  return static_cast<int>(rounded);
}

struct RasterSource::Impl {
  // The file open in OpenImageIO (guarded by io_mutex); closed with the source.
  struct CloseReader {
    void operator()(detail::OiioReader* r) const { detail::Oiio().close(r); }
  };
  std::unique_ptr<detail::OiioReader, CloseReader> input;
  std::mutex io_mutex;
  std::size_t file_sample_bytes = 0;  // bytes of one sample as the file stores it
  std::function<void(const std::string&)> warn;
  std::atomic<bool> warned_range{false};
  // Decoding: for 8- and 16-bit samples a table from raw value to value
  // (NaN where the raw value is nodata in a one-channel raster); colour and
  // alpha channels of imagery have their own tables.
  std::vector<float> lut, alpha_lut;

  // The cache of decoded blocks (the library's one LRU), keyed by block
  // row * columns + column, charged their bytes; made when the budget is
  // known, at least one whole block so that the newest block always stays.
  std::size_t budget = 0;
  std::unique_ptr<internal::ByteLru<long long, RasterBlock>> cache;
  std::mutex stats_mutex;
  RasterCacheStats stats;  // block_reads, bytes_read, peak_bytes (guarded by stats_mutex)

  // Uncompressed TIFFs: the file mapped, and (striped files) each band of
  // block rows' range, shared by its blocks (guarded by bands_mutex).
  std::mutex bands_mutex;
  std::shared_ptr<const MappedPixels> mapped;
  std::vector<std::weak_ptr<MappedRange>> bands;
  // Other TIFFs libtiff decodes: the decoder, and locks that keep two
  // threads from decoding the same region at once (a region's lock is its
  // key's, or its band's for a whole band, modulo their number).
  std::unique_ptr<TiffPixels> decoded;
  std::array<std::mutex, 16> region_mutex;
  // Memory for the blocks of decoded reads (all but mapped files).
  std::shared_ptr<BlockPool> pool;

  void Insert(long long key, std::shared_ptr<const RasterBlock> block) {
    const std::size_t bytes = block->bytes();
    cache->Insert(key, std::move(block), bytes);
    const std::size_t held = cache->stats().bytes;
    std::lock_guard lock(stats_mutex);
    stats.bytes_read += bytes;
    ++stats.block_reads;
    stats.peak_bytes = std::max(stats.peak_bytes, held);
  }

  std::shared_ptr<const RasterBlock> Find(long long key) {
    const auto hit = cache->Find(key);
    return hit ? *hit : nullptr;
  }
};

RasterSource::RasterSource()
    : impl_(std::make_unique<Impl>()), decoder_(std::make_unique<PixelDecoder>()) {}
RasterSource::~RasterSource() = default;

std::unique_ptr<RasterSource> RasterSource::Open(const std::string& path,
                                                 const RasterOpenOptions& options) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    throw InputError("cannot open " + Quote(path) + ": " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) throw InputError("cannot open " + Quote(path) + ": it is a directory");
  if (access(path.c_str(), R_OK) != 0) {
    throw InputError("cannot open " + Quote(path) + ": " + std::strerror(errno));
  }
  if (st.st_size == 0) throw InputError(Quote(path) + ": empty file, not an image");

  // TIFFs: tag types and the image size first, from the directory itself:
  // libtiff and OpenImageIO skip a mistyped tag silently and refuse absurd
  // sizes with a vague message.
  const detail::TiffDirectoryScan scan = detail::ScanTiffDirectory(path);
  constexpr auto kSide = static_cast<std::uint64_t>(kMaxSide);
  if (scan.read && (scan.width < 1 || scan.height < 1 || scan.width > kSide ||
                    scan.height > kSide ||
                    scan.width * scan.height > static_cast<std::uint64_t>(kMaxPixels))) {
    throw InputError(UnusableSize(path, scan.width, scan.height));
  }

  std::unique_ptr<RasterSource> source(new RasterSource());
  Impl& impl = *source->impl_;
  impl.warn = options.warn;
  impl.budget = options.cache_bytes;
  // A file that starts like a TIFF is read by the TIFF reader only: when it
  // is damaged, OpenImageIO would otherwise try every other format's reader
  // on it (LibRaw's among them), slowly and for nothing.
  bool tiff_magic = false;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    char magic[4] = {};
    const std::size_t n = std::fread(magic, 1, 4, f);
    std::fclose(f);
    tiff_magic = n == 4 && (std::memcmp(magic, "II*\0", 4) == 0 || std::memcmp(magic, "MM\0*", 4) == 0 ||
                            std::memcmp(magic, "II+\0", 4) == 0 || std::memcmp(magic, "MM\0+", 4) == 0);
  }
  // A TIFF whose pixels libtiff reads (in place, or decoded: ProbeTiff)
  // needs nothing of OpenImageIO (whose module costs 0.45 s of libraries to
  // load). Every other file is opened through OpenImageIO.
  detail::OiioImageInfo s;
  TiffProbe probe;
  if (tiff_magic) probe = ProbeTiff(path, &s);
  const std::shared_ptr<const MappedPixels> premapped = probe.mapped;
  impl.decoded = std::move(probe.decoded);
  if (!premapped && !impl.decoded) {
    // The module missing (or left out of this build) is this file's problem.
    const detail::OiioApi& oiio = [&]() -> const detail::OiioApi& {
      try {
        return detail::Oiio();
      } catch (const std::runtime_error& e) {
        throw InputError(Quote(path) + ": " + e.what());
      }
    }();
    std::string why;
    impl.input.reset(oiio.open(path.c_str(), tiff_magic ? "tiff" : nullptr, &s, &why));
    if (!impl.input && tiff_magic) {
      throw InputError(Quote(path) + ": corrupt or truncated TIFF file: its directory cannot be read");
    }
    if (!impl.input) {
      if (why.empty()) why = "unknown format";
      throw InputError(Quote(path) + ": not an image that can be read (" + why + ")");
    }
  }
  RasterSpec& spec = source->spec_;
  spec.path = path;
  spec.format = s.format;
  spec.width = s.width;
  spec.height = s.height;
  spec.channels = s.channels;
  if (s.width <= 0 || s.height <= 0 || s.width > kMaxSide || s.height > kMaxSide ||
      static_cast<long long>(s.width) * s.height > kMaxPixels) {
    throw InputError(UnusableSize(path, s.width, s.height));
  }
  if (s.channels < 1 || s.channels > 4) {
    throw InputError(Quote(path) + ": " + std::to_string(s.channels) +
                     " channels are not supported (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA)");
  }
  if (s.mixed_types) {
    throw InputError(Quote(path) + ": channels of different sample types are not supported");
  }
  switch (s.type) {
    case detail::OiioType::kUInt8: spec.type = SampleType::kUInt8; break;
    case detail::OiioType::kUInt16: spec.type = SampleType::kUInt16; break;
    case detail::OiioType::kInt16: spec.type = SampleType::kInt16; break;
    case detail::OiioType::kFloat32: spec.type = SampleType::kFloat32; break;
    case detail::OiioType::kFloat64:
      spec.type = SampleType::kFloat64;
      if (impl.warn) {
        impl.warn(Quote(path) + ": float64 samples are read as float32 (about 7 significant digits)");
      }
      break;
    default:
      throw InputError(Quote(path) + ": sample type " + s.type_name +
                       " is not supported (supported: uint8, uint16, int16, float32, float64)");
  }
  impl.file_sample_bytes = spec.type == SampleType::kUInt8 ? 1
                           : spec.type == SampleType::kFloat32 ? 4
                           : spec.type == SampleType::kFloat64 ? 8
                                                               : 2;
  spec.tiled = s.tile_width > 0 && s.tile_height > 0 && s.tile_depth <= 1;
  spec.tile_width = s.tile_width;
  spec.tile_height = s.tile_height;

  bool georeferenced = false;
  if (spec.format == "tiff") {
    const detail::GeoTiffInfo geo = detail::ReadGeoTiff(path, spec.width, spec.height);
    spec.nodata = geo.nodata;
    spec.scale = geo.scale;
    spec.offset = geo.offset;
    if (geo.georeferenced) {
      spec.geo = geo.geo;
      georeferenced = true;
    }
  }
  if (options.extent) {
    if (georeferenced && impl.warn) {
      impl.warn("RasterOpenOptions::extent overrides the georeferencing of " + Quote(path) + " (" + spec.geo.crs + ")");
    }
    const Extent& e = *options.extent;
    spec.geo = GeoReference{};
    spec.geo.west = e.west;
    spec.geo.north = e.north;
    spec.geo.lon_step = (e.east - e.west) / spec.width;
    spec.geo.lat_step = (e.north - e.south) / spec.height;
    spec.geo.crs = "RasterOpenOptions::extent";
  } else if (!georeferenced) {
    throw InputError(Quote(path) +
                     " has no georeferencing: add RasterOpenOptions::extent (W, S, E, N degrees; "
                     "-180, -90, 180, 90 if it covers the whole planet)");
  }
  if (options.imagery && *options.imagery && spec.type != SampleType::kUInt8) {
    throw InputError(Quote(path) + ": only uint8 samples can be imagery, this file has " +
                     SampleTypeName(spec.type));
  }
  spec.imagery = options.imagery ? *options.imagery
                                 : spec.type == SampleType::kUInt8 && spec.channels >= 3;
  spec.srgb = spec.imagery && options.linear_light;

  // Decoding tables for 8- and 16-bit samples.
  if (spec.type == SampleType::kUInt8 || spec.type == SampleType::kUInt16 ||
      spec.type == SampleType::kInt16) {
    const int n = spec.type == SampleType::kUInt8 ? 256 : 65536;
    impl.lut.resize(n);
    impl.alpha_lut.resize(n);
    const float kNaN = std::numeric_limits<float>::quiet_NaN();
    for (int code = 0; code < n; ++code) {
      // The raw value of this code: int16 codes are the two's complement bits.
      const double raw = spec.type == SampleType::kInt16 ? static_cast<std::int16_t>(code) : code;
      float v;
      if (spec.imagery) {
        v = spec.srgb ? SrgbToLinear(static_cast<float>(raw / 255.0)) : static_cast<float>(raw / 255.0);
        impl.alpha_lut[code] = static_cast<float>(raw / 255.0);
      } else {
        v = static_cast<float>(raw * spec.scale + spec.offset);
        impl.alpha_lut[code] = v;
      }
      if (spec.channels == 1 && spec.nodata && raw == *spec.nodata) v = kNaN;
      impl.lut[code] = std::isfinite(v) ? v : kNaN;
    }
  }
  PixelDecoder& d = *source->decoder_;
  d.lut = impl.lut.empty() ? nullptr : impl.lut.data();
  d.alpha_lut = impl.alpha_lut.empty() ? nullptr : impl.alpha_lut.data();
  d.channels = spec.channels;
  d.alpha = spec.has_alpha();
  d.multi_nodata = spec.nodata.has_value() && spec.channels > 1;
  d.float_nodata = spec.nodata.has_value() && spec.type == SampleType::kFloat32;
  d.nodata = spec.nodata.value_or(0);
  d.nodata_f = static_cast<float>(d.nodata);
  d.lut_always_valid =
      d.lut && !d.multi_nodata &&
      std::none_of(impl.lut.begin(), impl.lut.end(), [](float v) { return std::isnan(v); }) &&
      std::none_of(impl.alpha_lut.begin(), impl.alpha_lut.end(), [](float v) { return std::isnan(v); });
  d.scale = static_cast<float>(spec.scale);
  d.offset = static_cast<float>(spec.offset);

  // Blocks: see BlockSizeFor.
  source->block_size_ = BlockSizeFor(spec.tiled, spec.tile_width, spec.tile_height);
  {
    const std::size_t stored_sample = spec.type == SampleType::kFloat64 ? 4 : StoredSampleBytes(spec.type);
    impl.pool = std::make_shared<BlockPool>(static_cast<std::size_t>(source->block_size_) *
                                            source->block_size_ * spec.channels * stored_sample);
  }
  if (spec.format == "tiff" && !impl.decoded) {
    impl.mapped = premapped ? premapped : MappedPixels::Map(path, spec, source->block_size_);
    if (impl.mapped) impl.budget = std::min(impl.budget, kMappedCacheBytes);
    if (impl.mapped && !impl.mapped->tiled()) {
      impl.bands.resize((spec.height + source->block_size_ - 1) / source->block_size_);
    }
  }
  impl.cache = std::make_unique<internal::ByteLru<long long, RasterBlock>>(
      std::max(impl.budget, impl.pool->slot_bytes()));
  return source;
}

RasterCacheStats RasterSource::cache_stats() const {
  RasterCacheStats s;
  {
    std::lock_guard lock(impl_->stats_mutex);
    s = impl_->stats;
  }
  s.hits = impl_->cache->stats().hits;
  return s;
}

std::shared_ptr<const RasterBlock> RasterSource::Block(int x, int y) const {
  Impl& impl = *impl_;
  const int b = block_size_;
  const int columns = (spec_.width + b - 1) / b;
  const int bx = x / b, by = y / b;
  const long long key = static_cast<long long>(by) * columns + bx;
  if (auto hit = impl.Find(key)) return hit;

  if (impl.mapped) {  // the file's bytes in place: no read, no copy
    auto block = std::make_shared<RasterBlock>();
    block->x0 = bx * b;
    block->y0 = by * b;
    block->width = std::min(b, spec_.width - block->x0);
    block->height = std::min(b, spec_.height - block->y0);
    block->channels = spec_.channels;
    block->type = spec_.type;
    block->stride = impl.mapped->row_bytes();
    auto range = std::make_shared<MappedRange>();
    if (impl.mapped->tiled()) {
      range->map = impl.mapped;
      range->offset = impl.mapped->TileOffset(bx, by);
      range->bytes = block->stride * b;
      impl.mapped->Prefetch(range->offset, range->bytes);
      block->pixels = impl.mapped->At(range->offset);
      block->owner = std::move(range);
    } else {
      block->pixels = impl.mapped->At(impl.mapped->PixelOffset(block->x0, block->y0));
      std::lock_guard lock(impl.bands_mutex);
      std::shared_ptr<MappedRange> band = impl.bands[by].lock();
      if (!band) {
        band = std::move(range);
        band->map = impl.mapped;
        band->offset = impl.mapped->PixelOffset(0, block->y0);
        band->bytes = static_cast<std::uint64_t>(block->stride) * block->height;
        impl.mapped->Prefetch(band->offset, band->bytes);
        impl.bands[by] = band;
      }
      block->owner = std::move(band);
    }
    impl.Insert(key, block);
    return block;
  }

  // What to read: tiled files read the block's own tiles where the block is
  // whole tiles; other files read the whole band of rows (every block in it)
  // at once, since decoding a strip or JPEG costs the full width anyway.
  const bool by_tiles = spec_.tiled && b % spec_.tile_width == 0 && b % spec_.tile_height == 0;
  // One reader of a region at a time: OpenImageIO's reader is one handle
  // (all reads in turn); libtiff's decoder reads different regions at once.
  std::unique_lock<std::mutex> io =
      impl.decoded ? std::unique_lock(impl.region_mutex[static_cast<std::size_t>(
                                          by_tiles ? key : by) %
                                      impl.region_mutex.size()])
                   : std::unique_lock(impl.io_mutex);
  if (auto hit = impl.Find(key)) return hit;  // another thread loaded it

  const int y0 = by * b, y1 = std::min(spec_.height, y0 + b);
  const int x0 = by_tiles ? bx * b : 0;
  const int x1 = by_tiles ? std::min(spec_.width, x0 + b) : spec_.width;
  const int w = x1 - x0, h = y1 - y0, nc = spec_.channels;
  const std::size_t count = static_cast<std::size_t>(w) * h * nc;
  // A tiled read of one block's region goes straight into a block's slot
  // (no copy); other reads go to this thread's scratch and are cut up
  // below (float64: narrowed on the way).
  const bool direct = by_tiles && spec_.type != SampleType::kFloat64;
  std::shared_ptr<unsigned char> slot = direct ? impl.pool->Take() : nullptr;
  // The scratch is kept for the thread's next read up to 64 MiB (a band of
  // 256 rows of a 65536-pixel-wide RGBA raster); larger reads get their own.
  thread_local std::vector<unsigned char> kept;
  std::vector<unsigned char> own;
  const std::size_t read_bytes = count * impl.file_sample_bytes;
  std::vector<unsigned char>& scratch = read_bytes <= (std::size_t{64} << 20) ? kept : own;
  if (!direct && scratch.size() < read_bytes) scratch.resize(read_bytes);
  unsigned char* target = direct ? slot.get() : scratch.data();
  std::string why;
  const bool read_ok =
      impl.decoded ? impl.decoded->Read(x0, x1, y0, y1, target, &why)
                   : detail::Oiio().read(impl.input.get(), by_tiles, x0, x1, y0, y1, nc, target, &why);
  if (!read_ok) {
    if (why.empty()) why = "read failed";
    throw InputError(Quote(spec_.path) + ": cannot read pixels of rows " + std::to_string(y0) +
                     ".." + std::to_string(y1 - 1) + " (" + why + "): the file is corrupt or truncated");
  }

  // float64 is narrowed to float32 here (no data and values beyond the
  // float32 range become NaN); other types stay as the file has them.
  const SampleType stored = spec_.type == SampleType::kFloat64 ? SampleType::kFloat32 : spec_.type;
  if (spec_.type == SampleType::kFloat64) {
    // In place: sample k's float32 goes to bytes 4k.., before its float64
    // at 8k.. and after every sample before it was read.
    bool lost_range = false;
    const float kNaN = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t k = 0; k < count; ++k) {
      double r;
      std::memcpy(&r, target + k * 8, 8);
      float f = static_cast<float>(r);
      if (spec_.nodata && r == *spec_.nodata) f = kNaN;
      if (std::isfinite(r) && !std::isfinite(f)) {
        lost_range = true;
        f = kNaN;
      }
      std::memcpy(target + k * 4, &f, 4);
    }
    if (lost_range && impl.warn && !impl.warned_range.exchange(true)) {
      impl.warn(Quote(spec_.path) + ": float64 values beyond the float32 range became no data");
    }
  }
  const std::size_t sample = stored == SampleType::kUInt8 ? 1 : stored == SampleType::kFloat32 ? 4 : 2;
  if (direct) {
    auto block = std::make_shared<RasterBlock>();
    block->x0 = x0;
    block->y0 = y0;
    block->width = w;
    block->height = h;
    block->channels = nc;
    block->type = stored;
    block->pixels = slot.get();
    block->stride = static_cast<std::size_t>(w) * nc * sample;
    block->owner = std::move(slot);
    impl.Insert(key, block);
    return block;
  }
  const unsigned char* values = target;

  // Cut the decoded region into blocks and insert them all.
  std::shared_ptr<const RasterBlock> wanted;
  for (int cx0 = x0; cx0 < x1; cx0 += b) {
    auto piece = std::make_shared<RasterBlock>();
    piece->x0 = cx0;
    piece->y0 = y0;
    piece->width = std::min(b, x1 - cx0);
    piece->height = h;
    piece->channels = nc;
    piece->type = stored;
    const std::size_t row_bytes = static_cast<std::size_t>(piece->width) * nc * sample;
    std::shared_ptr<unsigned char> piece_slot = impl.pool->Take();
    for (int row = 0; row < h; ++row) {
      std::memcpy(piece_slot.get() + static_cast<std::size_t>(row) * row_bytes,
                  values + (static_cast<std::size_t>(row) * w + (cx0 - x0)) * nc * sample, row_bytes);
    }
    piece->pixels = piece_slot.get();
    piece->stride = row_bytes;
    piece->owner = std::move(piece_slot);
    const long long k = static_cast<long long>(by) * columns + cx0 / b;
    if (k == key) wanted = piece;
    impl.Insert(k, std::move(piece));
  }
  return wanted;
}

bool RasterSource::Decode(const RasterBlock& block, int x, int y, float* out) const {
  return decoder_->Decode(block, x, y, out);
}

std::vector<float> RasterSource::PixelValues(int x, int y) const {
  std::vector<float> v(spec_.channels);
  if (!Decode(*Block(x, y), x, y, v.data())) {
    std::fill(v.begin(), v.end(), std::numeric_limits<float>::quiet_NaN());
  }
  return v;
}

}  // namespace planet
