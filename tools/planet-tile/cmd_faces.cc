// planet-tile faces: the six cube faces of a raster at one size, as images,
// for inspection and comparison with other tools.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "cli_util.h"
#include "planet/image_io.h"
#include "planet/resample.h"

namespace planet::cli {
namespace {

namespace fs = std::filesystem;

// Hands bands of rows, which the resampling workers finish in any order, to
// an ImageWriter in order: a band that comes early waits (in its buffer)
// until the rows before it are written. Buffers are reused.
class OrderedRows {
 public:
  // Starts a new image at row 0.
  void Start(ImageWriter& writer) {
    std::lock_guard lock(mutex_);
    writer_ = &writer;
    next_ = 0;
    for (auto& [row, band] : pending_) spare_.push_back(std::move(band.bytes));
    pending_.clear();
  }
  // A buffer for a band (empty; its capacity kept from earlier bands).
  std::vector<std::uint8_t> TakeBuffer() {
    std::lock_guard lock(mutex_);
    if (spare_.empty()) return {};
    std::vector<std::uint8_t> b = std::move(spare_.back());
    spare_.pop_back();
    return b;
  }
  // Rows [y0, y1) of the image, encoded; called from any thread.
  void Put(int y0, int y1, std::vector<std::uint8_t> band) {
    std::lock_guard lock(mutex_);
    pending_.emplace(y0, Band{y1, std::move(band)});
    for (auto it = pending_.find(next_); it != pending_.end(); it = pending_.find(next_)) {
      writer_->WriteRows(it->first, it->second.end, it->second.bytes.data());
      next_ = it->second.end;
      spare_.push_back(std::move(it->second.bytes));
      pending_.erase(it);
    }
  }

 private:
  struct Band {
    int end;
    std::vector<std::uint8_t> bytes;
  };
  std::mutex mutex_;
  ImageWriter* writer_ = nullptr;
  int next_ = 0;
  std::map<int, Band> pending_;
  std::vector<std::vector<std::uint8_t>> spare_;
};

struct FacesOptions {
  std::string input;
  std::string output;
  int size = 1024;
  std::string method = kDefaultMappingName;
  std::optional<double> param;
  std::string filter = "bilinear";
  std::string body = "wgs84";
  RasterInputOptions raster;
  int threads = 0;
  bool force = false;
  std::string format = "tif";
  int supersample = 16;
  double max_error = 0.01;
};

int RunFaces(const FacesOptions& o) {
  if (o.size < 1 || o.size > 32768) {
    throw UsageError("--size must lie in [1, 32768], got " + std::to_string(o.size));
  }
  const Mapping mapping = MappingFromOptions(o.method, o.param);
  const Body body = BodyFromOption(o.body);
  const std::optional<ResampleFilter> filter = ParseResampleFilter(o.filter);
  if (!filter) {
    throw UsageError("unknown filter '" + o.filter + "' (known: nearest, bilinear, bicubic)");
  }
  if (o.threads < 0) throw UsageError("-j must be at least 1 (0: all cores)");
  if (!(o.max_error >= 0 && o.max_error <= 1)) {
    throw UsageError("--max-error must lie in [0, 1] input pixels");
  }
  if (o.supersample < 1 || o.supersample > 64) {
    throw UsageError("--supersample must lie in [1, 64], got " + std::to_string(o.supersample));
  }
  if (o.format != "tif" && o.format != "png") {
    throw UsageError("--format must be tif or png, got '" + o.format + "'");
  }

  if (fs::exists(o.output) && !o.force) {
    throw UsageError("output '" + o.output + "' exists: choose another -o or add --force");
  }
  const OpenedRaster raster = OpenRasterInput(o.input, o.raster);
  const RasterSpec& spec = raster.source->spec();
  if (!raster.imagery && o.format == "png") {
    throw UsageError("elevation faces are float32: use --format tif (png is for imagery)");
  }

  // Everything goes into a fresh directory beside the output, renamed into
  // place once all six faces are written.
  const fs::path out(o.output);
  const fs::path partial = out.string() + ".partial-" + std::to_string(getpid());
  fs::remove_all(partial);
  fs::create_directories(partial);
  try {
    ResampleOptions ro;
    ro.filter = *filter;
    ro.threads = o.threads;
    ro.max_supersample = o.supersample;
    ro.max_coordinate_error = o.max_error;
    const bool terminal = isatty(2);
    const auto start = std::chrono::steady_clock::now();
    // Each face is resampled in chunks of rows on the worker threads, which
    // also encode them; the chunks are written in order as they complete,
    // so memory holds a few chunks, not whole faces.
    // Imagery is RGBA (transparent where the input has no data), or RGB
    // where no output pixel can be transparent: an input without alpha or
    // no data that covers the whole sphere (every longitude, both poles).
    const GeoReference& g = spec.geo;
    const bool covers_sphere = g.PeriodColumns(spec.width) > 0 && g.north >= 90 &&
                               g.north - spec.height * g.lat_step <= -90;
    const bool opaque = raster.imagery && !spec.has_alpha() && !spec.nodata && covers_sphere;
    const int out_channels = raster.imagery ? (opaque ? 3 : 4) : spec.channels;
    const std::size_t pixel_bytes = raster.imagery ? out_channels : sizeof(float) * spec.channels;
    OrderedRows ordered;
    // North to south (the north face, the four around the equator, the
    // south face): JPEG and PNG inputs decode from the top down
    // (raster_stream.h), so each face finds most of its rows decoded.
    constexpr Face kNorthToSouth[kFaceCount] = {4, 0, 1, 2, 3, 5};
    for (int k = 0; k < kFaceCount; ++k) {
      const Face face = kNorthToSouth[k];
      if (terminal) std::fprintf(stderr, "\rresampling face %d/6", k + 1);
      const std::string path =
          (partial / ("face-" + std::to_string(face) + "." + o.format)).string();
      ImageWriter writer(path, o.size, o.size, out_channels,
                         raster.imagery ? ImageWriter::Sample::kUInt8 : ImageWriter::Sample::kFloat32);
      ordered.Start(writer);
      ResampleRows(*raster.source, body, mapping, FaceGrid::WholeFace(face, o.size), ro,
                   [&](int y0, int y1, const float* values) {
                     const std::size_t pixels = static_cast<std::size_t>(o.size) * (y1 - y0);
                     std::vector<std::uint8_t> band = ordered.TakeBuffer();
                     band.resize(pixels * pixel_bytes);
                     if (opaque) {
                       EncodeRgb8(std::span<const float>(values, pixels * spec.channels),
                                  spec.channels, spec.srgb, band.data());
                     } else if (raster.imagery) {
                       EncodeRgba8(std::span<const float>(values, pixels * spec.channels),
                                   spec.channels, spec.srgb, band.data());
                     } else {
                       std::memcpy(band.data(), values, band.size());
                     }
                     ordered.Put(y0, y1, std::move(band));
                   });
      writer.Commit();
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (terminal) std::fprintf(stderr, "\r");
    if (fs::exists(out)) fs::remove_all(out);
    fs::rename(partial, out);
    std::printf("wrote 6 faces of %d x %d (%s, %s, %s) to %s in %.2f s (%.1f Mpixel/s)\n", o.size,
                o.size, mapping.ToString().c_str(), ResampleFilterName(*filter),
                !raster.imagery ? "float32 TIFF"
                : opaque        ? (o.format == "png" ? "RGB PNG" : "RGB TIFF")
                                : (o.format == "png" ? "RGBA PNG" : "RGBA TIFF"),
                out.string().c_str(),
                seconds, 6.0 * o.size * o.size / seconds / 1e6);
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(partial, ignored);
    throw;
  }
  return 0;
}

}  // namespace

void AddFacesCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<FacesOptions>();
  CLI::App* cmd = app.add_subcommand(
      "faces", "Resample a raster onto the six cube faces at one size and write them as images");
  cmd->add_option("input", o->input, "Input raster (GeoTIFF, or an image with --extent/--global)")
      ->required();
  cmd->add_option("-o,--output", o->output, "Output directory (face-0 .. face-5)")->required();
  cmd->add_option("--size", o->size, "Face size in pixels")->capture_default_str();
  AddMappingOptions(*cmd, o->method, o->param);
  cmd->add_option("--filter", o->filter, "nearest, bilinear or bicubic")->capture_default_str();
  AddBodyOption(*cmd, o->body);
  AddRasterInputOptions(*cmd, o->raster);
  cmd->add_option("-j,--threads", o->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--force", o->force, "Replace an existing output directory");
  cmd->add_option("--supersample", o->supersample,
                  "Most samples per pixel axis where a pixel covers many input pixels (1: point "
                  "sampling only)")
      ->capture_default_str();
  cmd->add_option("--max-error", o->max_error,
                  "Largest error of interpolated input coordinates, input pixels (0: exact "
                  "chain at every pixel)")
      ->capture_default_str();
  cmd->add_option("--format", o->format, "tif (float32 or RGBA8) or png (imagery only)")
      ->capture_default_str();
  cmd->callback([&run, o] { run = [o] { return RunFaces(*o); }; });
}

}  // namespace planet::cli
