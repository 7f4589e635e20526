// planet-tile merge: finishes a partitioned build (docs/cluster.md).
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "cli_util.h"
#include "planet/pyramid.h"

namespace planet::cli {
namespace {

struct MergeOptions {
  std::string output;
  std::optional<int> partitions;
  int threads = 0;
  int memory_mb = 256;
  bool force = false;
};

int RunMerge(const MergeOptions& o) {
  if (o.memory_mb < 1) throw UsageError("--memory-mb must be at least 1");
  if (o.threads < 0) throw UsageError("-j must be at least 1 (0: all cores)");
  if (o.partitions && (*o.partitions < 1 || *o.partitions > PyramidPartition::kMaxPartitions)) {
    throw UsageError("--partitions must lie in [1, " +
                     std::to_string(PyramidPartition::kMaxPartitions) + "]");
  }
  PyramidMergeOptions mo;
  mo.output = o.output;
  mo.partitions = o.partitions;
  mo.threads = o.threads;
  mo.force = o.force;
  mo.memory_budget = static_cast<std::size_t>(o.memory_mb) << 20;
  ProgressLine line;
  if (isatty(2)) mo.progress = [&line](const BuildProgress& p) { line(p); };
  BuildResult r;
  try {
    r = MergePyramidPartitions(mo);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const PyramidManifest& m = r.manifest;
  if (r.already_complete) {
    std::printf("pyramid %s is already merged (%llu tiles)\n", o.output.c_str(),
                static_cast<unsigned long long>(m.total_tiles()));
    return 0;
  }
  const BuildTimings& t = r.timings;
  std::printf("merged pyramid %s: levels 0..%d, %llu tiles of %d+2x%d px (%s, %s), %llu "
              "written by the merge, %llu kept from an interrupted merge\n",
              o.output.c_str(), m.max_level, static_cast<unsigned long long>(m.total_tiles()),
              m.format.layout.tile_size, m.format.layout.border, TileDataTypeName(m.format.type),
              TileEncodingName(m.format.encoding),
              static_cast<unsigned long long>(r.tiles_written),
              static_cast<unsigned long long>(r.tiles_skipped));
  std::printf("time %.2f s; thread-seconds: mip %.2f, borders %.2f, encode %.2f, write %.2f\n",
              t.wall, t.mip, t.borders, t.encode, t.write);
  std::printf("look at it: planet-tile info %s; planet-tile verify %s\n", o.output.c_str(),
              o.output.c_str());
  return 0;
}

}  // namespace

void AddMergeCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "merge",
      "Finish a partitioned build (planet-tile build --partition I/N): check that every "
      "partition is done, build the levels above them and move the pyramid into place, "
      "byte-identical to a single-process build");
  cmd->add_option("-o,--output", o->output, "The output every partition was built with")
      ->required();
  cmd->add_option("--partitions", o->partitions,
                  "N of the partitions to merge (default: the one N they were run with)");
  cmd->add_option("-j,--threads", o->threads, "Worker threads (0: all cores)")
      ->capture_default_str();
  cmd->add_option("--memory-mb", o->memory_mb,
                  "Interiors of a level kept in memory up to this size, else in a temporary file")
      ->capture_default_str();
  cmd->add_flag("--force", o->force, "Replace a finished pyramid at the output");
  cmd->callback([&run, o] { run = [o] { return RunMerge(*o); }; });
}

}  // namespace planet::cli
