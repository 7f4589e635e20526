// planet-tile build: a raster in, a pyramid of seamless tiles out.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <memory>
#include <vector>
#include <numbers>
#include <string>

#include "cli_util.h"
#include "planet/mosaic.h"
#include "planet/pyramid.h"

namespace planet::cli {
namespace {

struct BuildOptions {
  std::vector<std::string> inputs;
  std::string input_list;  ///< --inputs LIST
  std::string output;
  std::string priority = "later";
  std::string vertical = "unspecified";
  std::string output_vertical;  ///< empty: see ResolveOutputVertical
  std::string geoid;
  std::string format = "directory";
  int tile_size = 256;
  int border = 1;
  std::optional<int> max_level;
  std::string data_type = "float32";
  double scale = 1, offset = 0;
  std::string tile_format = "auto";
  std::string method = kDefaultMappingName;
  std::optional<double> param;
  std::string body = "wgs84";
  std::string filter = "bilinear";
  RasterInputOptions raster;
  int threads = 0;
  int memory_mb = 256;
  bool force = false, resume = false;
  std::string partition;  ///< "I/N", empty: the whole build
  bool status = false;
};

// "1-3, 5, 7-9": the 1-based indexes where `flags` is set (or unset).
std::string IndexRuns(const std::vector<char>& flags, bool set) {
  std::string s;
  for (std::size_t i = 0; i < flags.size();) {
    if ((flags[i] != 0) != set) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < flags.size() && (flags[j + 1] != 0) == set) ++j;
    s += (s.empty() ? "" : ", ") + std::to_string(i + 1);
    if (j > i) s += "-" + std::to_string(j + 1);
    i = j + 1;
  }
  return s.empty() ? "none" : s;
}

// planet-tile build ... --status: which partitions are done. Exit 0 when
// every partition of a count is (or the pyramid is finished), else 3.
int RunStatus(const BuildOptions& o) {
  std::optional<int> count;
  if (!o.partition.empty()) {
    try {
      count = ParsePartition(o.partition).count;
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  const PartitionedBuildStatus st = ReadPartitionedBuildStatus(o.output);
  std::vector<PartitionSetStatus> sets = st.sets;
  if (count && std::none_of(sets.begin(), sets.end(),
                            [&](const PartitionSetStatus& s) { return s.count == *count; })) {
    PartitionSetStatus none;
    none.count = *count;
    none.started.assign(*count, 0);
    none.done.assign(*count, 0);
    sets.push_back(none);
  }
  bool all_done = false;
  for (const PartitionSetStatus& s : sets) {
    if (count && s.count != *count) continue;
    const bool done = s.done_count() == s.count;
    all_done = all_done || done;
    std::printf("%s: %d of %d partitions done\n", o.output.c_str(), s.done_count(), s.count);
    std::printf("  done:      %s\n", IndexRuns(s.done, true).c_str());
    std::printf("  not done:  %s\n", IndexRuns(s.done, false).c_str());
    std::vector<char> running(s.count);
    for (int i = 0; i < s.count; ++i) running[i] = s.started[i] && !s.done[i];
    std::printf("  started, not done: %s\n", IndexRuns(running, true).c_str());
    if (done) {
      std::printf("  all done: planet-tile merge -o %s%s\n", o.output.c_str(),
                  sets.size() > 1 ? (" --partitions " + std::to_string(s.count)).c_str() : "");
    }
  }
  if (sets.empty()) {
    if (st.finished && !st.staged) {
      std::printf("%s: a finished pyramid (no build staged)\n", o.output.c_str());
      return 0;
    }
    std::printf("%s: %s\n", o.output.c_str(),
                st.staged ? "a build is staged, without partitions" : "no build staged");
  }
  return all_done ? 0 : 3;
}

// The output datum: --output-vertical, else the inputs' declared datum.
VerticalDatum OutputVertical(const BuildOptions& o, VerticalDatum input) {
  if (o.output_vertical.empty()) return input;
  const auto d = ParseVerticalDatum(o.output_vertical);
  if (!d || *d == VerticalDatum::kUnspecified) {
    throw UsageError("--output-vertical must be ellipsoid or geoid, got '" + o.output_vertical +
                     "'");
  }
  return *d;
}

int RunBuild(const BuildOptions& o) {
  if (o.status) return RunStatus(o);
  PyramidBuildOptions po;
  if (!o.partition.empty()) {
    try {
      po.partition = ParsePartition(o.partition);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  if (o.format == "directory") {
    po.store = StoreFormat::kDirectory;
  } else if (o.format == "archive") {
    po.store = StoreFormat::kArchive;
  } else {
    throw UsageError("--format must be directory or archive, got '" + o.format + "'");
  }
  const std::optional<TileDataType> type = ParseTileDataType(o.data_type);
  if (!type || *type == TileDataType::kRgba8) {
    throw UsageError("--data-type must be float32 or int16, got '" + o.data_type + "'");
  }
  if (o.tile_format != "auto" && !ParseTileEncoding(o.tile_format)) {
    throw UsageError("--tile-format must be auto, png, zstd, deflate or raw, got '" + o.tile_format +
                     "'");
  }
  const std::optional<ResampleFilter> filter = ParseResampleFilter(o.filter);
  if (!filter) {
    throw UsageError("unknown filter '" + o.filter + "' (known: nearest, bilinear, bicubic)");
  }
  if (o.memory_mb < 1) throw UsageError("--memory-mb must be at least 1");
  const Mapping mapping = MappingFromOptions(o.method, o.param);
  const Body body = BodyFromOption(o.body);
  po.output = o.output;
  po.layout = {o.tile_size, o.border};
  po.max_level = o.max_level;
  po.elevation_type = *type;
  po.scale = o.scale;
  po.offset = o.offset;
  po.resample.filter = *filter;
  po.threads = o.threads;
  po.force = o.force;
  po.resume = o.resume;
  po.memory_budget = static_cast<std::size_t>(o.memory_mb) << 20;
  // Checks that do not need the input first, so that a usage error never
  // waits for a large file.
  po.imagery = false;
  po.elevation_type = TileDataType::kFloat32;
  po.encoding = TileEncoding::kZstd;
  try {
    po.Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  po.elevation_type = *type;

  const std::vector<std::string> paths = CollectInputs(o.inputs, o.input_list);
  const auto priority = ParseMosaicPriority(o.priority);
  if (!priority) throw UsageError("--priority must be later or resolution, got '" + o.priority + "'");
  const auto vertical = ParseVerticalDatum(o.vertical);
  if (!vertical) {
    throw UsageError("--vertical must be ellipsoid or geoid, got '" + o.vertical + "'");
  }
  MosaicOptions mo;
  mo.raster = MakeRasterOpenOptions(o.raster);
  mo.priority = *priority;
  mo.output_vertical = OutputVertical(o, *vertical);
  mo.geoid_path = o.geoid;
  if (!o.geoid.empty() && VerticalShiftSign(*vertical, mo.output_vertical) == 0) {
    throw UsageError("--geoid is used only to convert between --vertical and --output-vertical "
                     "datums that differ");
  }
  std::vector<MosaicInput> inputs;
  for (const std::string& p : paths) inputs.push_back({p, *vertical});
  const std::unique_ptr<RasterMosaic> mosaic = RasterMosaic::Open(inputs, mo);
  po.imagery = mosaic->imagery();
  if (po.imagery && o.data_type != "float32") {
    throw UsageError("--data-type applies to elevation; '" + paths.front() + "' is imagery");
  }
  if (o.tile_format == "auto") {
    po.encoding = po.imagery || *type == TileDataType::kInt16 ? TileEncoding::kPng
                                                              : TileEncoding::kZstd;
  } else {
    po.encoding = *ParseTileEncoding(o.tile_format);
  }
  try {
    po.Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!po.max_level) {
    const RasterSpec& spec = mosaic->info(mosaic->finest()).spec;
    const int level = ChooseMaxLevel(spec.geo, mapping, o.tile_size);
    const double km = body.equatorial_radius() / 1000;
    std::printf("max level %d (chosen: input pixels %.3g km, level %d pixels at most %.3g km; "
                "--max-level overrides)\n",
                level, std::min(spec.geo.lat_step, spec.geo.lon_step) * std::numbers::pi / 180 * km, level,
                MaxPixelAngle(mapping, o.tile_size, level) * km);
    std::fflush(stdout);
  }
  ProgressLine line;
  if (isatty(2)) po.progress = [&line](const BuildProgress& p) { line(p); };
  BuildResult r;
  try {
    r = BuildPyramid(*mosaic, body, mapping, po);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const PyramidManifest& m = r.manifest;
  if (po.partition) {
    const PyramidPartition& p = *po.partition;
    const PartitionPlan& plan = *r.plan;
    const std::size_t first = plan.first[p.index - 1], last = plan.first[p.index];
    if (r.already_complete) {
      std::printf("partition %d/%d of %s is already done\n", p.index, p.count, o.output.c_str());
    } else if (first == last) {
      std::printf("partition %d/%d of %s: no units (%zu units at level %d for %d partitions): "
                  "done\n",
                  p.index, p.count, o.output.c_str(), plan.first[p.count], plan.unit_level,
                  p.count);
    } else {
      const BuildTimings& t = r.timings;
      std::printf("partition %d/%d of %s: units %zu-%zu of %zu at level %d (%llu tiles at "
                  "level %d), levels %d..%d: %llu tiles written, %llu kept, %llu halo tiles "
                  "computed\n",
                  p.index, p.count, o.output.c_str(), first + 1, last, plan.first[p.count],
                  plan.unit_level, static_cast<unsigned long long>(plan.weight[p.index - 1]),
                  m.max_level, m.max_level, plan.unit_level,
                  static_cast<unsigned long long>(r.tiles_written),
                  static_cast<unsigned long long>(r.tiles_skipped),
                  static_cast<unsigned long long>(r.halo_tiles));
      std::printf("time %.2f s; thread-seconds: resample %.2f, mip %.2f, borders %.2f, "
                  "encode %.2f, write %.2f\n",
                  t.wall, t.resample, t.mip, t.borders, t.encode, t.write);
    }
    std::printf("when all %d are done (planet-tile build %s -o %s --status): planet-tile merge "
                "-o %s\n",
                p.count, paths.size() == 1 ? paths.front().c_str() : "INPUTS...", o.output.c_str(),
                o.output.c_str());
    return 0;
  }
  if (r.already_complete) {
    std::printf("pyramid %s is already complete (%llu tiles)\n", o.output.c_str(),
                static_cast<unsigned long long>(m.total_tiles()));
    return 0;
  }
  const BuildTimings& t = r.timings;
  if (paths.size() > 1) {
    // Pieces on one grid are read as one raster (mosaic.h): say how many
    // sources the inputs make, and how many of them join several.
    std::size_t runs = 0;
    for (std::size_t s = 0; s < mosaic->source_count(); ++s) runs += mosaic->source_inputs(s).size() > 1;
    std::printf("%zu inputs (priority: %s), read as %zu source%s (%zu of pieces on one grid)\n",
                paths.size(), MosaicPriorityName(*priority), mosaic->source_count(),
                mosaic->source_count() == 1 ? "" : "s", runs);
  }
  std::printf("wrote %s pyramid %s: levels 0..%d, %llu tiles of %d+2x%d px (%s, %s), "
              "%llu written, %llu kept from the interrupted build\n",
              StoreFormatName(po.store), o.output.c_str(), m.max_level,
              static_cast<unsigned long long>(m.total_tiles()), o.tile_size, o.border,
              TileDataTypeName(m.format.type), TileEncodingName(m.format.encoding),
              static_cast<unsigned long long>(r.tiles_written),
              static_cast<unsigned long long>(r.tiles_skipped));
  std::printf("time %.2f s, %.1f Mpixel/s; thread-seconds: resample %.2f, mip %.2f, "
              "borders %.2f, encode %.2f, write %.2f\n",
              t.wall, r.pixels / t.wall / 1e6, t.resample, t.mip, t.borders, t.encode, t.write);
  std::printf("look at it: planet-tile info %s; planet-tile verify %s; planet-tile sample "
              "--pyramid %s --lat 27.988 --lon 86.925\n",
              o.output.c_str(), o.output.c_str(), o.output.c_str());
  return 0;
}

}  // namespace

void AddBuildCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<BuildOptions>();
  CLI::App* cmd = app.add_subcommand(
      "build",
      "Build a pyramid: per cube face a mipmap quadtree of tiles with borders copied from "
      "their neighbours (seamless across cube edges), as a directory or a SQLite archive");
  cmd->add_option("inputs", o->inputs,
                  "Input rasters (GeoTIFF, or images with --extent/--global); where they overlap "
                  "later ones win (see --priority)");
  cmd->add_option("--inputs", o->input_list,
                  "A file listing input rasters, one path per line (after those given as "
                  "arguments)");
  cmd->add_option("--priority", o->priority,
                  "Where inputs overlap: later (later inputs win) or resolution (the finest wins)")
      ->capture_default_str();
  cmd->add_option("--vertical", o->vertical,
                  "Vertical datum of the elevation inputs: ellipsoid or geoid (orthometric)");
  cmd->add_option("--geoid", o->geoid,
                  "Global raster of geoid undulations in metres (e.g. egm96_15.tif) for datum "
                  "conversions");
  cmd->add_option("--output-vertical", o->output_vertical,
                  "Vertical datum of the pyramid's heights: ellipsoid or geoid (default: the "
                  "inputs')");
  cmd->add_option("-o,--output", o->output, "Output pyramid (directory or archive file)")
      ->required();
  cmd->add_option("--format", o->format, "directory or archive (one SQLite file)")
      ->capture_default_str();
  cmd->add_option("--tile-size", o->tile_size, "Interior pixels per tile side: 64..1024, a "
                                               "power of two")
      ->capture_default_str();
  cmd->add_option("--border", o->border, "Border pixels on each side, 1..4")->capture_default_str();
  cmd->add_option("--max-level", o->max_level,
                  "Deepest level (default: the first whose pixels are as fine as the input's)");
  cmd->add_option("--data-type", o->data_type, "Elevation samples: float32 or int16")
      ->capture_default_str();
  cmd->add_option("--scale", o->scale, "int16: value = code * scale + offset")
      ->capture_default_str();
  cmd->add_option("--offset", o->offset, "int16: value = code * scale + offset")
      ->capture_default_str();
  cmd->add_option("--tile-format", o->tile_format,
                  "Tile encoding: auto, png (imagery, int16), zstd, deflate or raw (float32)")
      ->capture_default_str();
  AddMappingOptions(*cmd, o->method, o->param);
  AddBodyOption(*cmd, o->body);
  cmd->add_option("--filter", o->filter, "nearest, bilinear or bicubic")->capture_default_str();
  AddRasterInputOptions(*cmd, o->raster);
  cmd->add_option("-j,--threads", o->threads, "Worker threads (0: all cores)")
      ->capture_default_str();
  cmd->add_option("--memory-mb", o->memory_mb,
                  "Interiors of a level kept in memory up to this size, else in a temporary file")
      ->capture_default_str();
  cmd->add_flag("--force", o->force, "Replace an existing output (or interrupted build)");
  cmd->add_flag("--resume", o->resume,
                "Finish an interrupted build of the same input and options");
  cmd->add_option("--partition", o->partition,
                  "I/N: build only partition I of N (1 <= I <= N) into the shared output, "
                  "resuming its earlier run; then `planet-tile merge -o OUTPUT` "
                  "(docs/cluster.md)");
  cmd->add_flag("--status", o->status,
                "Say which partitions of OUTPUT are done (with --partition I/N: of N) and exit: "
                "0 when all are, 3 when not");
  cmd->callback([&run, o] { run = [o] { return RunBuild(*o); }; });
}

}  // namespace planet::cli
