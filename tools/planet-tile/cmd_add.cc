// planet-tile add: new inputs into a finished pyramid, rebuilding only the
// tiles they touch.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.h"
#include "planet/pyramid.h"

namespace planet::cli {
namespace {

struct AddOptions {
  std::string pyramid;
  std::vector<std::string> inputs;
  std::string input_list;
  std::string vertical = "unspecified";
  int cache_mb = 512;
  int threads = 0;
  int memory_mb = 256;
};

int RunAdd(const AddOptions& o) {
  const std::vector<std::string> paths = CollectInputs(o.inputs, o.input_list);
  const auto vertical = ParseVerticalDatum(o.vertical);
  if (!vertical) throw UsageError("--vertical must be ellipsoid or geoid, got '" + o.vertical + "'");
  if (o.cache_mb < 1 || o.cache_mb > (1 << 20)) {
    throw UsageError("--cache-mb must lie in [1, 1048576], got " + std::to_string(o.cache_mb));
  }
  if (o.memory_mb < 1) throw UsageError("--memory-mb must be at least 1");
  if (o.threads < 0) throw UsageError("-j must be at least 1 (0: all cores)");
  PyramidAddOptions ao;
  ao.pyramid = o.pyramid;
  for (const std::string& p : paths) ao.inputs.push_back({p, *vertical});
  ao.threads = o.threads;
  ao.cache_bytes = static_cast<std::size_t>(o.cache_mb) << 20;
  ao.memory_budget = static_cast<std::size_t>(o.memory_mb) << 20;
  ProgressLine line;
  if (isatty(2)) ao.progress = [&line](const BuildProgress& p) { line(p); };
  AddResult r;
  try {
    r = AddToPyramid(ao);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  for (const std::string& p : r.already_applied) {
    std::printf("%s: already applied to %s, skipped\n", p.c_str(), o.pyramid.c_str());
  }
  if (!r.changed) {
    std::printf("%s unchanged\n", o.pyramid.c_str());
    return 0;
  }
  const BuildTimings& t = r.timings;
  std::printf("added to %s (now %zu inputs)%s: %llu deepest tiles resampled, %llu tiles "
              "written, %llu kept byte for byte\n",
              o.pyramid.c_str(), r.manifest.inputs.size(),
              r.full_rebuild ? " (the maximum level changed: rebuilt whole)" : "",
              static_cast<unsigned long long>(r.resampled),
              static_cast<unsigned long long>(r.tiles_written),
              static_cast<unsigned long long>(r.tiles_kept));
  std::printf("time %.2f s; thread-seconds: resample %.2f, mip %.2f, borders %.2f, encode %.2f, "
              "write %.2f\n",
              t.wall, t.resample, t.mip, t.borders, t.encode, t.write);
  return 0;
}

}  // namespace

void AddAddCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<AddOptions>();
  CLI::App* cmd = app.add_subcommand(
      "add",
      "Add inputs to a finished pyramid: rebuilds only the tiles they touch and their "
      "ancestors, keeps every other tile byte for byte (the same as building all inputs)");
  cmd->add_option("pyramid", o->pyramid, "A pyramid made by planet-tile build")->required();
  cmd->add_option("inputs", o->inputs, "Input rasters to add, applied after the pyramid's own");
  cmd->add_option("--inputs", o->input_list, "A file listing input rasters, one path per line");
  cmd->add_option("--vertical", o->vertical,
                  "Vertical datum of the new elevation inputs: ellipsoid or geoid (converted to "
                  "the pyramid's with its geoid grid)");
  cmd->add_option("--cache-mb", o->cache_mb, "Input block cache, MiB")->capture_default_str();
  cmd->add_option("-j,--threads", o->threads, "Worker threads (0: all cores)")
      ->capture_default_str();
  cmd->add_option("--memory-mb", o->memory_mb,
                  "Interiors of a level kept in memory up to this size, else in a temporary file")
      ->capture_default_str();
  cmd->callback([&run, o] { run = [o] { return RunAdd(*o); }; });
}

}  // namespace planet::cli
