// RasterSource: opening a raster (its spec, georeferencing and decoding
// tables) and its block cache. The pixels come from one of five back ends:
// a TIFF mapped in place or decoded by libtiff (raster_tiff.h), a JPEG or
// PNG decoded row by row (raster_stream.h), any other image OpenImageIO
// reads (the module, oiio_module.h), or a function that gives them
// (FromReader: a mosaic's pieces as one raster, a raster GDAL reads:
// raster_gdal.cc); decoded blocks live
// in a BlockPool (block_pool.h) and the cache is the library's ByteLru.
#include "planet/raster.h"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <thread>
#include <unordered_map>

#include "block_pool.h"
#include "byte_lru.h"
#include "geotiff.h"
#include "oiio_module.h"
#include "raster_block.h"
#include "raster_open.h"
#include "raster_stream.h"
#include "raster_tiff.h"
#include "srgb.h"

namespace planet {
namespace {

using internal::BlockPool;
using internal::BlockSizeFor;
using internal::kMaxPixels;
using internal::kMaxSide;
using internal::MappedPixels;
using internal::MappedRange;
using internal::ProbeTiff;
using internal::StoredSampleBytes;
using internal::TiffPixels;
using internal::TiffProbe;

std::string Quote(const std::string& path) { return "'" + path + "'"; }

// The message for a raster of `width` x `height` pixels that is refused.
template <typename Int>
std::string UnusableSize(const std::string& path, Int width, Int height) {
  return Quote(path) + ": unusable size " + std::to_string(width) + " x " +
         std::to_string(height) + " pixels (each side must be 1.." + std::to_string(kMaxSide) +
         ", at most " + std::to_string(kMaxPixels) + " pixels in all)";
}

// sRGB transfer function, decoded to linear light.
float SrgbToLinear(float c) { return static_cast<float>(detail::SrgbToLinear(c)); }

// Narrows `count` float64 samples at `bytes` to float32 in place (sample
// k's float32 goes to bytes 4k.., before its float64 at 8k.. and after every
// sample before it was read); no data and values beyond the float32 range
// become NaN. Returns whether any value was beyond the range.
bool NarrowFloat64(const RasterSpec& spec, std::size_t count, unsigned char* bytes) {
  bool lost_range = false;
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t k = 0; k < count; ++k) {
    double r;
    std::memcpy(&r, bytes + k * 8, 8);
    float f = static_cast<float>(r);
    if (spec.nodata && r == *spec.nodata) f = kNaN;
    if (std::isfinite(r) && !std::isfinite(f)) {
      lost_range = true;
      f = kNaN;
    }
    std::memcpy(bytes + k * 4, &f, 4);
  }
  return lost_range;
}

}  // namespace

namespace detail {

void PlaceRaster(RasterSpec& spec, bool georeferenced, const RasterOpenOptions& options) {
  const std::string& path = spec.path;
  if (options.extent) {
    if (georeferenced && options.warn) {
      options.warn("RasterOpenOptions::extent overrides the georeferencing of " + Quote(path) + " (" + spec.geo.crs + ")");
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
}

}  // namespace detail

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
  // A JPEG or PNG decoded row by row (raster_stream.h; guarded by io_mutex),
  // and a thread that decodes it ahead into the cache from the first read
  // on (DecodeAhead), so that decoding overlaps the resampling of the rows
  // already decoded; stopped and joined when the source goes.
  std::unique_ptr<internal::StreamPixels> stream;
  std::once_flag ahead_once;
  std::thread ahead;
  std::atomic<bool> stop_ahead{false};
  void DecodeAhead(const RasterSpec& spec, int b);
  void StopAhead() {
    stop_ahead = true;
    if (ahead.joinable()) ahead.join();
  }
  // A raster whose pixels a function gives (FromReader): each block is one
  // call, into its slot (a region's lock is its key's).
  RegionReader reader;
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

  // Block (bx, by) of `spec`'s raster (blocks of b pixels a side, cache
  // key `key`), not cached yet: from the mapped file, or read and decoded
  // (with the blocks beside it that the same read gives).
  std::shared_ptr<const RasterBlock> MappedBlock(const RasterSpec& spec, int b, int bx, int by,
                                                 long long key);
  std::shared_ptr<const RasterBlock> ReadBlocks(const RasterSpec& spec, int b, int bx, int by,
                                                long long key);
  std::shared_ptr<const RasterBlock> ReadRegion(const RasterSpec& spec, int b, int bx, int by,
                                                long long key, bool by_tiles);
  std::shared_ptr<const RasterBlock> StreamBand(const RasterSpec& spec, int b, int by,
                                                long long key);

  std::shared_ptr<const RasterBlock> Find(long long key) {
    const auto hit = cache->Find(key);
    return hit ? *hit : nullptr;
  }
};

RasterSource::RasterSource()
    : impl_(std::make_unique<Impl>()), decoder_(std::make_unique<PixelDecoder>()) {}
RasterSource::~RasterSource() { impl_->StopAhead(); }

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
  // JPEGs and PNGs: decoded row by row here (raster_stream.h), unless of a
  // kind only OpenImageIO reads (CMYK, interlaced).
  if (!tiff_magic) impl.stream = internal::StreamPixels::Open(path, &s);
  // Any other raster: GDAL's, where its module is here and it reads the
  // file (with its georeferencing), else OpenImageIO's. The JPEGs and PNGs
  // the row-by-row reader leaves (CMYK, interlaced) go to OpenImageIO.
  if (!tiff_magic && !impl.stream && !internal::StreamPixels::Claims(path)) {
    if (std::unique_ptr<RasterSource> g = detail::OpenWithGdal(path, options)) return g;
  }
  if (!premapped && !impl.decoded && !impl.stream) {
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
  detail::PlaceRaster(spec, georeferenced, options);

  source->InitDecoding();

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

void RasterSource::InitDecoding() {
  const RasterSpec& spec = spec_;
  Impl& impl = *impl_;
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
  PixelDecoder& d = *decoder_;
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
}

std::unique_ptr<RasterSource> RasterSource::FromReader(RasterSpec spec, RegionReader read,
                                                       std::size_t cache_bytes) {
  const std::string what = "RasterSource::FromReader (" + Quote(spec.path) + "): ";
  constexpr int kMaxReaderSide = 1 << 30;
  if (spec.width < 1 || spec.height < 1 || spec.width > kMaxReaderSide ||
      spec.height > kMaxReaderSide) {
    throw std::invalid_argument(what + "size " + std::to_string(spec.width) + " x " +
                                std::to_string(spec.height) + " (each side must be 1..2^30)");
  }
  if (spec.channels < 1 || spec.channels > 4) {
    throw std::invalid_argument(what + std::to_string(spec.channels) + " channels (1..4)");
  }
  if (spec.type == SampleType::kFloat64) {
    throw std::invalid_argument(what + "float64 samples (give float32)");
  }
  if (spec.imagery && spec.type != SampleType::kUInt8 && spec.type != SampleType::kFloat32) {
    throw std::invalid_argument(what + "imagery must be uint8 or float32");
  }
  if (!spec.imagery) spec.srgb = false;
  const GeoReference& g = spec.geo;
  if (!(g.lon_step > 0) || !(g.lat_step > 0) || !std::isfinite(g.lon_step) ||
      !std::isfinite(g.lat_step) || !std::isfinite(g.west) || !std::isfinite(g.north)) {
    throw std::invalid_argument(what + "steps must be positive and finite, the origin finite");
  }
  if (!read) throw std::invalid_argument(what + "no reader");
  std::unique_ptr<RasterSource> source(new RasterSource());
  source->spec_ = std::move(spec);
  source->spec_.tiled = false;
  Impl& impl = *source->impl_;
  impl.reader = std::move(read);
  impl.file_sample_bytes = StoredSampleBytes(source->spec_.type);
  source->InitDecoding();
  source->block_size_ = 256;
  impl.pool = std::make_shared<BlockPool>(static_cast<std::size_t>(256) * 256 *
                                          source->spec_.channels * impl.file_sample_bytes);
  impl.budget = cache_bytes;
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
  if (impl.stream) {
    std::call_once(impl.ahead_once, [&] {
      impl.ahead = std::thread([&impl, spec = &spec_, b] { impl.DecodeAhead(*spec, b); });
    });
  }
  return impl.mapped ? impl.MappedBlock(spec_, b, bx, by, key) : impl.ReadBlocks(spec_, b, bx, by, key);
}

// The bands of a row-by-row file from the top, each decoded once into the
// cache unless a reader has it already, while the cache has room for one
// more (it never evicts what it decoded); a failure ends it (the reader
// that needs that band meets it again and reports it).
void RasterSource::Impl::DecodeAhead(const RasterSpec& spec, int b) {
  const int columns = (spec.width + b - 1) / b;
  const int band_count = (spec.height + b - 1) / b;
  const std::size_t band_bytes = static_cast<std::size_t>(spec.width) * std::min(b, spec.height) *
                                 spec.channels * StoredSampleBytes(spec.type);
  for (int band = 0; band < band_count && !stop_ahead; ++band) {
    std::lock_guard lock(io_mutex);
    if (cache->Find(static_cast<long long>(band) * columns, false)) continue;
    if (cache->stats().bytes + band_bytes > budget) return;
    try {
      StreamBand(spec, b, band, -1);
    } catch (...) {
      return;
    }
  }
}

// The file's bytes in place: no read, no copy.
std::shared_ptr<const RasterBlock> RasterSource::Impl::MappedBlock(const RasterSpec& spec, int b,
                                                                   int bx, int by, long long key) {
  auto block = std::make_shared<RasterBlock>();
  block->x0 = bx * b;
  block->y0 = by * b;
  block->width = std::min(b, spec.width - block->x0);
  block->height = std::min(b, spec.height - block->y0);
  block->channels = spec.channels;
  block->type = spec.type;
  block->stride = mapped->row_bytes();
  auto range = std::make_shared<MappedRange>();
  if (mapped->tiled()) {
    range->map = mapped;
    range->offset = mapped->TileOffset(bx, by);
    range->bytes = block->stride * b;
    mapped->Prefetch(range->offset, range->bytes);
    block->pixels = mapped->At(range->offset);
    block->owner = std::move(range);
  } else {
    block->pixels = mapped->At(mapped->PixelOffset(block->x0, block->y0));
    std::lock_guard lock(bands_mutex);
    std::shared_ptr<MappedRange> band = bands[by].lock();
    if (!band) {
      band = std::move(range);
      band->map = mapped;
      band->offset = mapped->PixelOffset(0, block->y0);
      band->bytes = static_cast<std::uint64_t>(block->stride) * block->height;
      mapped->Prefetch(band->offset, band->bytes);
      bands[by] = band;
    }
    block->owner = std::move(band);
  }
  Insert(key, block);
  return block;
}

// Decoded reads (libtiff's decoder or OpenImageIO's reader): the region
// that holds block (bx, by), cut into blocks that are all cached.
std::shared_ptr<const RasterBlock> RasterSource::Impl::ReadBlocks(const RasterSpec& spec, int b,
                                                                  int bx, int by, long long key) {
  const int columns = (spec.width + b - 1) / b;
  // What to read: tiled files read the block's own tiles where the block is
  // whole tiles; other files read the whole band of rows (every block in it)
  // at once, since decoding a strip or JPEG costs the full width anyway.
  const bool by_tiles =
      reader || (spec.tiled && b % spec.tile_width == 0 && b % spec.tile_height == 0);
  // One reader of a region at a time: OpenImageIO's reader is one handle
  // (all reads in turn); libtiff's decoder reads different regions at once.
  std::unique_lock<std::mutex> io =
      decoded || reader ? std::unique_lock(region_mutex[static_cast<std::size_t>(
                                          by_tiles ? key : by) %
                                      region_mutex.size()])
                   : std::unique_lock(io_mutex);
  if (auto hit = Find(key)) return hit;  // another thread loaded it
  // A row-by-row decoder passes the bands between its row and this one's:
  // they are kept (cached ones skipped), so that each is decoded once while
  // the cache holds them.
  if (stream) {
    for (int band = stream->next_row() % b == 0 ? stream->next_row() / b : by; band < by; ++band) {
      if (!cache->Find(static_cast<long long>(band) * columns, false)) {
        StreamBand(spec, b, band, -1);
      }
    }
    return StreamBand(spec, b, by, key);
  }
  return ReadRegion(spec, b, bx, by, key, by_tiles);
}

// A band of a row-by-row file: each row decoded into one small buffer and
// copied into its blocks' slots (no band-sized scratch to fault in).
std::shared_ptr<const RasterBlock> RasterSource::Impl::StreamBand(const RasterSpec& spec, int b,
                                                                  int by, long long key) {
  const int columns = (spec.width + b - 1) / b;
  const int y0 = by * b, h = std::min(b, spec.height - y0), nc = spec.channels;
  const std::size_t sample = StoredSampleBytes(spec.type);
  thread_local std::vector<unsigned char> row;
  row.resize(static_cast<std::size_t>(spec.width) * nc * sample);
  std::vector<std::shared_ptr<unsigned char>> slots(static_cast<std::size_t>(columns));
  for (auto& slot : slots) slot = pool->Take();
  for (int y = y0; y < y0 + h; ++y) {
    std::string why;
    if (!stream->ReadRows(y, y + 1, row.data(), &why)) {
      throw InputError(Quote(spec.path) + ": cannot read pixels of row " + std::to_string(y) + " (" +
                       why + "): the file is corrupt or truncated");
    }
    for (int c = 0; c < columns; ++c) {
      const int w = std::min(b, spec.width - c * b);
      const std::size_t row_bytes = static_cast<std::size_t>(w) * nc * sample;
      std::memcpy(slots[c].get() + static_cast<std::size_t>(y - y0) * row_bytes,
                  row.data() + static_cast<std::size_t>(c) * b * nc * sample, row_bytes);
    }
  }
  std::shared_ptr<const RasterBlock> wanted;
  for (int c = 0; c < columns; ++c) {
    auto piece = std::make_shared<RasterBlock>();
    piece->x0 = c * b;
    piece->y0 = y0;
    piece->width = std::min(b, spec.width - c * b);
    piece->height = h;
    piece->channels = nc;
    piece->type = spec.type;
    piece->pixels = slots[c].get();
    piece->stride = static_cast<std::size_t>(piece->width) * nc * sample;
    piece->owner = std::move(slots[c]);
    const long long k = static_cast<long long>(by) * columns + c;
    if (k == key) wanted = piece;
    Insert(k, std::move(piece));
  }
  return wanted;
}

// Reads the region that holds block (bx, by) (its tiles, or the band of its
// rows) and caches its blocks; the one of `key` is returned (null if none
// is). Called with the region's lock held.
std::shared_ptr<const RasterBlock> RasterSource::Impl::ReadRegion(const RasterSpec& spec, int b,
                                                                  int bx, int by, long long key,
                                                                  bool by_tiles) {
  const int columns = (spec.width + b - 1) / b;
  const int y0 = by * b, y1 = std::min(spec.height, y0 + b);
  const int x0 = by_tiles ? bx * b : 0;
  const int x1 = by_tiles ? std::min(spec.width, x0 + b) : spec.width;
  const int w = x1 - x0, h = y1 - y0, nc = spec.channels;
  const std::size_t count = static_cast<std::size_t>(w) * h * nc;
  // A tiled read of one block's region goes straight into a block's slot
  // (no copy); other reads go to this thread's scratch and are cut up
  // below (float64: narrowed on the way).
  const bool direct = by_tiles && spec.type != SampleType::kFloat64;
  std::shared_ptr<unsigned char> slot = direct ? pool->Take() : nullptr;
  // The scratch is kept for the thread's next read up to 64 MiB (a band of
  // 256 rows of a 65536-pixel-wide RGBA raster); larger reads get their own.
  thread_local std::vector<unsigned char> kept;
  std::vector<unsigned char> own;
  const std::size_t read_bytes = count * file_sample_bytes;
  std::vector<unsigned char>& scratch = read_bytes <= (std::size_t{64} << 20) ? kept : own;
  if (!direct && scratch.size() < read_bytes) scratch.resize(read_bytes);
  unsigned char* target = direct ? slot.get() : scratch.data();
  std::string why;
  bool read_ok = true;
  if (reader) {
    reader(x0, y0, w, h, target, static_cast<std::size_t>(w) * nc * file_sample_bytes);
  } else {
    read_ok = decoded ? decoded->Read(x0, x1, y0, y1, target, &why)
                      : detail::Oiio().read(input.get(), by_tiles, x0, x1, y0, y1, nc, target, &why);
  }
  if (!read_ok) {
    if (why.empty()) why = "read failed";
    throw InputError(Quote(spec.path) + ": cannot read pixels of rows " + std::to_string(y0) +
                     ".." + std::to_string(y1 - 1) + " (" + why + "): the file is corrupt or truncated");
  }

  // float64 is narrowed to float32 here (no data and values beyond the
  // float32 range become NaN); other types stay as the file has them.
  const SampleType stored = spec.type == SampleType::kFloat64 ? SampleType::kFloat32 : spec.type;
  if (spec.type == SampleType::kFloat64 && NarrowFloat64(spec, count, target) && warn &&
      !warned_range.exchange(true)) {
    warn(Quote(spec.path) + ": float64 values beyond the float32 range became no data");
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
    Insert(key, block);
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
    std::shared_ptr<unsigned char> piece_slot = pool->Take();
    for (int row = 0; row < h; ++row) {
      std::memcpy(piece_slot.get() + static_cast<std::size_t>(row) * row_bytes,
                  values + (static_cast<std::size_t>(row) * w + (cx0 - x0)) * nc * sample, row_bytes);
    }
    piece->pixels = piece_slot.get();
    piece->stride = row_bytes;
    piece->owner = std::move(piece_slot);
    const long long k = static_cast<long long>(by) * columns + cx0 / b;
    if (k == key) wanted = piece;
    Insert(k, std::move(piece));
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
