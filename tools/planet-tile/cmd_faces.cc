// planet-tile faces: the six cube faces of a raster at one size, as images,
// for inspection and comparison with other tools.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli_util.h"
#include "planet/image_io.h"
#include "planet/resample.h"

namespace planet::cli {
namespace {

namespace fs = std::filesystem;

struct FacesOptions {
  std::string input;
  std::string output;
  int size = 1024;
  std::string method = "qsc";
  std::optional<double> param;
  std::string filter = "bilinear";
  std::string body = "wgs84";
  RasterInputOptions raster;
  int threads = 0;
  bool force = false;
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
  if (fs::exists(o.output) && !o.force) {
    throw UsageError("output '" + o.output + "' exists: choose another -o or add --force");
  }
  const OpenedRaster raster = OpenRasterInput(o.input, o.raster);
  const RasterSpec& spec = raster.source->spec();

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
    const bool terminal = isatty(2);
    const auto start = std::chrono::steady_clock::now();
    for (Face face = 0; face < kFaceCount; ++face) {
      if (terminal) std::fprintf(stderr, "\rresampling face %d/6", face + 1);
      const std::vector<float> values =
          Resample(*raster.source, body, mapping, FaceGrid::WholeFace(face, o.size), ro);
      const std::string name = "face-" + std::to_string(face);
      if (raster.imagery) {
        const std::vector<std::uint8_t> rgba = EncodeRgba8(values, spec.channels, spec.srgb);
        WritePng8((partial / (name + ".png")).string(), o.size, o.size, 4, rgba, 1);
      } else {
        WriteFloatTiff((partial / (name + ".tif")).string(), o.size, o.size, spec.channels, values);
      }
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (terminal) std::fprintf(stderr, "\r");
    if (fs::exists(out)) fs::remove_all(out);
    fs::rename(partial, out);
    std::printf("wrote 6 faces of %d x %d (%s, %s, %s) to %s in %.2f s (%.1f Mpixel/s)\n", o.size,
                o.size, mapping.ToString().c_str(), ResampleFilterName(*filter),
                raster.imagery ? "PNG RGBA imagery" : "float32 TIFF", out.string().c_str(),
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
  cmd->get_option("--method")->default_str("qsc");
  cmd->add_option("--filter", o->filter, "nearest, bilinear or bicubic")->capture_default_str();
  AddBodyOption(*cmd, o->body);
  AddRasterInputOptions(*cmd, o->raster);
  cmd->add_option("-j,--threads", o->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--force", o->force, "Replace an existing output directory");
  cmd->callback([&run, o] { run = [o] { return RunFaces(*o); }; });
}

}  // namespace planet::cli
