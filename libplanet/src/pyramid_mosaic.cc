// Pyramids of many inputs (RasterMosaic): the build, and adding inputs to a
// finished pyramid.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <unordered_map>
#include <unordered_set>

#include "planet/pyramid.h"
#include "build_record.h"
#include "mosaic_run.h"
#include "pyramid_build.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The tiles whose interiors the border of `tile` copies (BorderSourcePixel
// over its border pixels), memoised.
class BorderSources {
 public:
  explicit BorderSources(const TileLayout& layout) : layout_(layout) {}
  const std::vector<TileKey>& Of(const TileKey& tile) {
    auto it = memo_.find(tile.id());
    if (it != memo_.end()) return it->second;
    const int n = layout_.tile_size, b = layout_.border, size = n + 2 * b;
    std::vector<TileKey> out;
    for (int j = 0; j < size; ++j) {
      const bool inner_row = j >= b && j < n + b;
      for (int i = 0; i < size; i = (inner_row && i == b - 1) ? n + b : i + 1) {
        const TileKey s = BorderSourcePixel(tile, layout_, i, j).source;
        if (s == tile) continue;
        if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
      }
    }
    std::sort(out.begin(), out.end());
    return memo_.emplace(tile.id(), std::move(out)).first->second;
  }

 private:
  TileLayout layout_;
  std::unordered_map<std::uint64_t, std::vector<TileKey>> memo_;
};

bool Contains(const std::vector<TileKey>& sorted, const TileKey& key) {
  return std::binary_search(sorted.begin(), sorted.end(), key);
}

std::vector<TileKey> SortedUnique(std::vector<TileKey> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// The deepest tiles whose values can depend on `info`'s pixels: those
// meeting its extent grown by the filter's reach. A tap lies within the
// filter's radius (nearest 0.5, bilinear 1, bicubic 2 input pixels) of a
// sample point, a sample point within its output pixel, and interpolated
// coordinates within max_coordinate_error of the exact ones: the margin is
// that many input pixels plus one, and two output pixels (an output pixel
// spans at most twice its share of a face's 90 degrees on every mapping).
std::vector<TileKey> TilesInReach(const MosaicInputInfo& info, const ResampleOptions& r,
                                  const Body& body, const Mapping& mapping, int tile_size,
                                  int level) {
  if (info.global) return PyramidTiles(body, mapping, info.extent, true, level)[level];
  const double radius = r.filter == ResampleFilter::kNearest   ? 0.5
                        : r.filter == ResampleFilter::kBicubic ? 2.0
                                                               : 1.0;
  const double input_px = std::max(info.spec.geo.lat_step, info.spec.geo.lon_step);
  const double output_px = 2 * 90.0 / (static_cast<double>(tile_size) * std::ldexp(1.0, level));
  const double margin = (radius + 1 + r.max_coordinate_error) * input_px + 2 * output_px;
  Extent e = info.extent;
  e.south = std::max(-90.0, e.south - margin);
  e.north = std::min(90.0, e.north + margin);
  const double polemost = std::max(std::fabs(e.south), std::fabs(e.north));
  const double dlon = polemost < 89.9 ? margin / std::cos(polemost * std::acos(-1.0) / 180) : 360;
  bool whole = e.east - e.west + 2 * dlon >= 360;
  if (!whole) {
    e.west -= dlon;
    e.east += dlon;
  }
  if (whole) {
    e.west = -180;
    e.east = 180;
  }
  return PyramidTiles(body, mapping, e, false, level)[level];
}

}  // namespace

BuildResult BuildPyramid(const RasterMosaic& mosaic, const Body& body, const Mapping& mapping,
                         const PyramidBuildOptions& o) {
  const auto start = Clock::now();
  o.Validate();
  return detail::RunBuild(body, mapping, o, detail::PrepareBuild(mosaic, body, mapping, o), start);
}

AddResult AddToPyramid(const PyramidAddOptions& o) {
  const auto start = Clock::now();
  if (o.inputs.empty()) throw std::invalid_argument("add: no inputs to add");
  const std::unique_ptr<TileStore> store = TileStore::Open(o.pyramid);
  const PyramidManifest old = store->manifest();
  if (old.inputs.empty()) {
    throw std::invalid_argument("'" + o.pyramid +
                                "' lists no inputs (it was built before mosaics): build it again "
                                "with planet-tile build to add to it");
  }
  const detail::BuildRecord record = detail::BuildRecord::Parse(old.build_options, o.pyramid);

  // The recorded inputs must still be there as they were.
  for (const ManifestInput& in : old.inputs) {
    std::error_code ec;
    const auto size = fs::file_size(in.path, ec);
    if (ec) {
      throw InputError("input " + std::to_string(in.order) + " of '" + o.pyramid + "', '" +
                       in.path + "', is missing (add reopens every input by its recorded path)");
    }
    if (size != in.size) {
      throw InputError("input " + std::to_string(in.order) + " of '" + o.pyramid + "', '" +
                       in.path + "', has changed since it was applied (" + std::to_string(size) +
                       " bytes, recorded " + std::to_string(in.size) + ")");
    }
  }
  AddResult result;
  std::vector<MosaicInput> all;
  std::vector<std::pair<std::uint64_t, std::string>> seen;
  for (const ManifestInput& in : old.inputs) {
    const auto datum = ParseVerticalDatum(in.vertical);
    all.push_back({in.path, datum.value_or(VerticalDatum::kUnspecified)});
    seen.emplace_back(in.size, in.crc32);
  }
  const std::size_t old_count = all.size();
  for (const MosaicInput& in : o.inputs) {
    std::uint64_t size = 0;
    const std::string crc = detail::FileCrc32(in.path, &size);
    if (std::find(seen.begin(), seen.end(), std::make_pair(size, crc)) != seen.end()) {
      result.already_applied.push_back(in.path);
      continue;
    }
    seen.emplace_back(size, crc);
    all.push_back(in);
  }
  if (all.size() == old_count) {
    result.manifest = old;
    result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
    return result;
  }
  result.changed = true;

  // The build's options as recorded.
  const Body body = old.GetBody();
  const Mapping mapping = old.GetMapping();
  const bool imagery = old.kind == "imagery";
  MosaicOptions mo = record.mosaic_options(imagery);
  mo.raster.cache_bytes = o.cache_bytes;
  mo.max_open = o.max_open;
  mo.geoid_path = old.geoid_path;
  const std::unique_ptr<RasterMosaic> mosaic = RasterMosaic::Open(all, mo);

  PyramidBuildOptions po = record.build_options();
  po.output = o.pyramid;
  po.store = store->format();
  po.threads = o.threads;
  po.memory_budget = o.memory_budget;
  po.progress = o.progress;
  po.force = true;  // the result replaces the pyramid
  po.Validate();
  detail::BuildSetup setup = detail::PrepareBuild(*mosaic, body, mapping, po);
  PyramidManifest& m = setup.manifest;
  for (std::size_t i = 0; i < old_count; ++i) {
    if (m.inputs[i].crc32 != old.inputs[i].crc32) {
      throw InputError("input " + std::to_string(i + 1) + " of '" + o.pyramid + "', '" +
                       old.inputs[i].path + "', has changed since it was applied (CRC-32 " +
                       m.inputs[i].crc32 + ", recorded " + old.inputs[i].crc32 + ")");
    }
  }
  if (!old.geoid_path.empty() && m.geoid_crc32 != old.geoid_crc32) {
    throw InputError("the geoid grid '" + old.geoid_path + "' of '" + o.pyramid +
                     "' has changed since it was applied");
  }

  const int max_level = setup.max_level;
  const TileFormat& format = setup.format;
  if (max_level != old.max_level) {
    // Every tile changes: build the whole pyramid again.
    result.full_rebuild = true;
    BuildResult br = detail::RunBuild(body, mapping, po, std::move(setup), start);
    result.manifest = br.manifest;
    result.resampled = br.manifest.levels.back().tiles;
    result.tiles_written = br.tiles_written;
    result.timings = br.timings;
    return result;
  }

  // Changed interiors: the deepest tiles within the filter's reach of the
  // new inputs (TilesInReach: pieces on the grid of others are read across
  // their cuts), and their ancestors, where tiles hold the interiors the
  // build used (float32
  // exactly; int16 and alpha-less imagery rounded before use:
  // detail::RoundToStored). Imagery with alpha does not (a transparent pixel
  // and no data are stored alike): there every tile is made again.
  const std::vector<std::vector<TileKey>>& tiles = setup.tiles;
  const bool lossless = detail::TilesHoldInteriors(format, setup.channels);
  std::vector<std::vector<TileKey>> changed(max_level + 1), stored(max_level + 1),
      needed(max_level + 1);
  if (lossless) {
    std::vector<TileKey> deep;
    for (std::size_t i = old_count; i < all.size(); ++i) {
      for (const TileKey& t : TilesInReach(mosaic->info(i), po.resample, body, mapping,
                                           format.layout.tile_size, max_level)) {
        if (Contains(tiles[max_level], t)) deep.push_back(t);
      }
    }
    // An old input whose run's raster the new inputs move (another origin
    // or period: they join its run, fill its last gap, or extend its box
    // westward) reads its pixels at other coordinates: its tiles change too.
    std::vector<MosaicInputInfo> old_infos;
    for (std::size_t i = 0; i < old_count; ++i) old_infos.push_back(mosaic->info(i));
    std::vector<std::size_t> old_priority;
    for (const std::size_t i : mosaic->by_priority()) {
      if (i < old_count) old_priority.push_back(i);
    }
    const std::vector<detail::MosaicRun> old_runs = detail::FindRuns(old_infos, old_priority);
    for (const detail::MosaicRun& run : old_runs) {
      const GeoReference& was = run.info.spec.geo;
      const int was_period = was.PeriodColumns(run.info.spec.width);
      for (const std::size_t i : run.inputs) {
        const RasterSpec& now = mosaic->source_info(mosaic->source_of(i)).spec;
        if (now.geo.west == was.west && now.geo.north == was.north &&
            now.geo.lon_step == was.lon_step && now.geo.lat_step == was.lat_step &&
            now.geo.PeriodColumns(now.width) == was_period) {
          continue;
        }
        for (const TileKey& t : TilesInReach(mosaic->info(i), po.resample, body, mapping,
                                             format.layout.tile_size, max_level)) {
          if (Contains(tiles[max_level], t)) deep.push_back(t);
        }
      }
    }
    changed[max_level] = SortedUnique(std::move(deep));
    for (int l = max_level - 1; l >= 0; --l) {
      std::vector<TileKey> up;
      for (const TileKey& t : changed[l + 1]) up.push_back(t.parent());
      changed[l] = SortedUnique(std::move(up));
    }
  } else {
    changed = tiles;
  }
  // Stored again: changed tiles and the tiles whose borders copy from them.
  // Needed interiors: those and the tiles their borders copy from.
  BorderSources sources(format.layout);
  for (int l = max_level; l >= 0; --l) {
    std::vector<TileKey> s = changed[l];
    std::vector<TileKey> candidates;
    for (const TileKey& c : changed[l]) {
      for (const TileKey& a : sources.Of(c)) {
        candidates.push_back(a);
        for (const TileKey& b : sources.Of(a)) candidates.push_back(b);
      }
    }
    for (const TileKey& t : SortedUnique(std::move(candidates))) {
      if (!Contains(tiles[l], t) || Contains(changed[l], t)) continue;
      const auto& from = sources.Of(t);
      if (std::any_of(from.begin(), from.end(),
                      [&](const TileKey& f) { return Contains(changed[l], f); })) {
        s.push_back(t);
      }
    }
    stored[l] = SortedUnique(std::move(s));
    std::vector<TileKey> k = stored[l];
    for (const TileKey& t : stored[l]) {
      for (const TileKey& f : sources.Of(t)) {
        if (Contains(tiles[l], f)) k.push_back(f);
      }
    }
    if (l < max_level) {
      // The children of changed tiles feed their mips.
      for (const TileKey& c : changed[l]) {
        for (const TileKey& ch : c.children()) {
          if (Contains(tiles[l + 1], ch) && !Contains(needed[l + 1], ch)) {
            throw std::logic_error("add: a child of a changed tile is not among the needed ones");
          }
        }
      }
    }
    needed[l] = SortedUnique(std::move(k));
  }

  // Stage the new pyramid beside the old one.
  const fs::path staging(o.pyramid + ".adding");
  fs::remove_all(staging);
  fs::create_directories(staging);
  auto writer = TileWriter::Create(po.store, format, staging.string(), false);
  const TileStore& old_store = *store;

  detail::LevelContext context =
      detail::BuildLevelContext(body, mapping, po, setup, *writer, staging);
  context.known = detail::KnownInteriors{&old_store, &changed, o.pyramid};
  std::uint64_t to_store = 0;
  std::vector<detail::LevelWork> levels;
  for (int l = max_level; l >= 0; --l) {
    detail::LevelWork w{l, &needed[l], std::vector<char>(needed[l].size(), 0)};
    for (std::size_t k = 0; k < needed[l].size(); ++k) {
      w.store[k] = Contains(stored[l], needed[l][k]) ? 1 : 0;
    }
    to_store += stored[l].size();
    levels.push_back(std::move(w));
  }
  detail::LevelLoop loop(std::move(context), changed[max_level].size(), to_store);
  try {
    loop.Run(levels, nullptr, nullptr);
  } catch (...) {
    writer.reset();
    fs::remove_all(staging);
    throw;
  }

  // Every other tile keeps its bytes, read and checked from the old
  // pyramid: hard links into the staged directory (a copy where links are
  // not possible), rows copied into an archive (TileWriter::PutFrom).
  std::vector<std::pair<TileKey, TileValueRange>> ranges = loop.ranges();
  const bool elevation = format.type != TileDataType::kRgba8;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int l = 0; l <= max_level; ++l) {
    for (const TileKey& key : tiles[l]) {
      if (Contains(stored[l], key)) continue;
      TileValueRange range{nan, nan};
      if (elevation) {
        const auto r = old_store.ValueRange(key);
        if (!r) throw InputError("'" + o.pyramid + "' has no value range for tile " + key.ToString());
        range = *r;
      }
      writer->PutFrom(key, old_store, range);
      ranges.emplace_back(key, range);
      ++result.tiles_kept;
    }
  }
  const double finish = detail::FinishPyramid(m, *writer, ranges, o.pyramid);
  result.manifest = m;
  result.resampled = changed[max_level].size();
  result.tiles_written = loop.written();
  result.timings = loop.timings();
  result.timings.write += finish;
  result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace planet
