// BuildPyramid: a single-process build's staging, resume and finish around
// the level loop (level_loop.cc). What a build derives from its input is in
// build_setup.cc, its record in build_record.cc, the options' checks in
// build_options.cc, the pyramid's geometry in pyramid_geometry.cc, a level's
// interiors in interior_store.cc, partitions and the merge in
// pyramid_partition.cc, mosaics and add in pyramid_mosaic.cc, VerifyPyramid
// in pyramid_verify.cc.
#include "planet/pyramid.h"


#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "planet/image_io.h"
#include "build_record.h"
#include "pyramid_build.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

}  // namespace

// ---------------------------------------------------------------------------
// The build.

std::string StagingPath(const std::string& output) { return output + ".partial"; }

namespace detail {

std::string ReadTextFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

double FinishPyramid(PyramidManifest& m, TileWriter& writer,
                     const std::vector<std::pair<TileKey, TileValueRange>>& ranges,
                     const std::string& output) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& [key, r] : ranges) {
    if (r.min == r.min) {
      lo = std::min(lo, static_cast<double>(r.min));
      hi = std::max(hi, static_cast<double>(r.max));
    }
  }
  m.value_min = lo <= hi ? lo : std::numeric_limits<double>::quiet_NaN();
  m.value_max = lo <= hi ? hi : std::numeric_limits<double>::quiet_NaN();
  const auto t0 = Clock::now();
  writer.Finish(m, ranges, output);
  if (fs::is_directory(output)) fs::remove(fs::path(output) / kBuildOptionsName);
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace detail

BuildResult BuildPyramid(const RasterSource& source, const Body& body, const Mapping& mapping,
                         const PyramidBuildOptions& o) {
  o.Validate();
  // A mosaic of the one source, read through it (not owned: the caller's).
  MosaicInput input{o.input_path.empty() ? source.spec().path : o.input_path, o.vertical};
  MosaicOptions mo;
  mo.output_vertical = o.vertical;
  const std::unique_ptr<RasterMosaic> mosaic = RasterMosaic::Of(
      std::shared_ptr<const RasterSource>(std::shared_ptr<void>(), &source), input, mo);
  return BuildPyramid(*mosaic, body, mapping, o);
}

namespace detail {

BuildResult RunBuild(const Body& body, const Mapping& mapping, const PyramidBuildOptions& o,
                     BuildSetup setup, Clock::time_point start) {
  if (o.partition) return detail::BuildPartition(body, mapping, o, std::move(setup), start);

  BuildResult result;
  result.chosen_level = setup.chosen_level;
  result.manifest = setup.manifest;
  PyramidManifest& m = result.manifest;
  const std::vector<std::vector<TileKey>>& tiles = setup.tiles;
  const int max_level = setup.max_level;

  // Where the build goes: refuse to overwrite by accident, and resume only
  // a build of the same input and options.
  const fs::path final_path(o.output), staging(StagingPath(o.output));
  const bool final_exists = fs::exists(fs::symlink_status(final_path));
  const bool staging_exists = fs::exists(staging);
  if (final_exists && !o.force) {
    if (!o.resume) {
      throw std::invalid_argument("output '" + o.output +
                                  "' exists: choose another output, or add "
                                  "PyramidBuildOptions::force to replace it or "
                                  "PyramidBuildOptions::resume to finish it");
    }
    if (!staging_exists) {
      std::unique_ptr<TileStore> existing;
      try {
        existing = TileStore::Open(o.output);
      } catch (const InputError& e) {
        throw std::invalid_argument("PyramidBuildOptions::resume: '" + o.output + "' exists but is not a pyramid (" +
                                    e.what() + ")");
      }
      if (!detail::SameBuild(existing->manifest().build_options, m.build_options)) {
        throw std::invalid_argument("PyramidBuildOptions::resume: '" + o.output +
                                    "' was built from another input or with other options");
      }
      // A build killed between its final rename and removing build.json.
      if (fs::is_directory(final_path)) fs::remove(final_path / detail::kBuildOptionsName);
      result.manifest = existing->manifest();
      result.already_complete = true;
      result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
      return result;
    }
  }
  if (staging_exists && o.resume && !fs::exists(staging / detail::kBuildOptionsName)) {
    // build.json is the first thing a build writes: a staging directory
    // without it was killed before anything else (only temporaries there):
    // start afresh. Anything else was not made by a build: refuse.
    bool only_temporaries = true;
    for (const auto& e : fs::recursive_directory_iterator(staging)) {
      if (e.is_regular_file() && e.path().filename().string().find(".tmp-") == std::string::npos) {
        only_temporaries = false;
      }
    }
    if (!only_temporaries) {
      throw std::invalid_argument("PyramidBuildOptions::resume: '" + staging.string() +
                                  "' holds no build.json, so it cannot be matched to this "
                                  "build (use PyramidBuildOptions::force to start over)");
    }
    fs::remove_all(staging);
  } else if (staging_exists) {
    if (o.resume) {
      const std::string saved = detail::ReadTextFile(staging / detail::kBuildOptionsName);
      if (!detail::SameBuild(saved, m.build_options)) {
        throw std::invalid_argument("PyramidBuildOptions::resume: the interrupted build in '" + staging.string() +
                                    "' used another input or other options (use "
                                    "PyramidBuildOptions::force to start over)");
      }
    } else if (o.force) {
      fs::remove_all(staging);
    } else {
      throw std::invalid_argument("an interrupted build of '" + o.output + "' is in '" +
                                  staging.string() +
                                  "': add PyramidBuildOptions::resume to finish it or "
                                  "PyramidBuildOptions::force to start over");
    }
  }
  if (o.force) fs::remove_all(PartitionsPath(o.output));
  const bool created_staging = !fs::exists(staging);
  {
    // build.json first: it marks the staging directory as this build's.
    fs::create_directories(staging);
    const std::string& text = m.build_options;
    WriteFileAtomically((staging / detail::kBuildOptionsName).string(),
                        std::span<const std::uint8_t>(
                            reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  }
  auto writer = TileWriter::Create(o.store, setup.format, staging.string(), o.resume);

  detail::LevelLoop loop(
      detail::BuildLevelContext(body, mapping, o, setup, *writer, staging),
      tiles[max_level].size(), m.total_tiles());
  std::vector<detail::LevelWork> levels;
  for (int level = max_level; level >= 0; --level) levels.push_back({level, &tiles[level], {}});
  try {
    loop.Run(levels, nullptr, nullptr);
  } catch (const InputError&) {
    writer.reset();
    if (created_staging) fs::remove_all(staging);
    throw;
  }
  if (m.kind == "elevation" &&
      std::none_of(loop.ranges().begin(), loop.ranges().end(),
                   [](const auto& kr) { return kr.second.min == kr.second.min; })) {
    // Elevation without a single valid value: a pyramid of nothing (a
    // wrong nodata value, or a file of NaNs) helps no one.
    writer.reset();
    fs::remove_all(staging);
    if (setup.mosaic->size() > 1) {
      throw InputError("every pixel of every input is no data (" +
                       std::to_string(m.inputs.size()) +
                       " inputs): the pyramid would hold nothing");
    }
    const RasterSpec& spec = setup.mosaic->info(0).spec;
    std::string nodata;
    if (spec.nodata) {
      char text[64];
      std::snprintf(text, sizeof text, "the nodata value %.17g, ", *spec.nodata);
      nodata = text;
    }
    throw InputError("'" + spec.path + "': every pixel is no data (" + nodata +
                     "NaN or infinite): the pyramid would hold nothing");
  }
  const double finish = detail::FinishPyramid(m, *writer, loop.ranges(), o.output);
  // A resume may have finished what partitions began: their state is spent.
  fs::remove_all(PartitionsPath(o.output));

  result.tiles_written = loop.written();
  result.tiles_skipped = loop.skipped();
  result.pixels = m.total_tiles() * static_cast<std::uint64_t>(setup.format.stored_size()) *
                  setup.format.stored_size();
  result.timings = loop.timings();
  result.timings.write += finish;
  result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace detail

}  // namespace planet
