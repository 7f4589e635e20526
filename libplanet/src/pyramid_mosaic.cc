// Pyramids of many inputs (RasterMosaic): the build, and adding inputs to a
// finished pyramid.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <unordered_map>
#include <unordered_set>

#include "planet/pyramid.h"
#include "pyramid_build.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using ordered_json = nlohmann::ordered_json;

struct MosaicSetup {
  detail::BuildSetup setup;
  std::shared_ptr<const MosaicTileIndex> index;
};

// PrepareBuild for a mosaic (see BuildPyramid(const RasterMosaic&, ...)).
MosaicSetup PrepareMosaicBuild(const RasterMosaic& mosaic, const Body& body,
                               const Mapping& mapping, const PyramidBuildOptions& o) {
  const int n = o.layout.tile_size;
  const int level =
      o.max_level ? *o.max_level : ChooseMaxLevel(mosaic.info(mosaic.finest()).spec.geo, mapping, n);
  PyramidBuildOptions po = o;
  po.max_level = level;
  po.input_path = mosaic.info(0).input.path;
  MosaicSetup r;
  {
    const std::shared_ptr<const RasterSource> first = mosaic.Acquire(0);
    r.setup = detail::PrepareBuild(*first, body, mapping, po);
  }
  detail::BuildSetup& setup = r.setup;
  setup.chosen_level = !o.max_level;
  r.index = std::make_shared<const MosaicTileIndex>(mosaic, body, mapping, level);
  setup.tiles = r.index->AllTiles();

  PyramidManifest& m = setup.manifest;
  m.levels.clear();
  for (int l = 0; l <= level; ++l) m.levels.push_back({l, setup.tiles[l].size()});
  // Coverage: the inputs' bounding box (informational; a reader lists the
  // tiles from `inputs`).
  m.global = false;
  m.west = m.south = std::numeric_limits<double>::infinity();
  m.east = m.north = -m.west;
  ordered_json inputs = ordered_json::array();
  for (std::size_t i = 0; i < mosaic.size(); ++i) {
    const MosaicInputInfo& info = mosaic.info(i);
    ManifestInput in;
    in.path = info.input.path;
    in.order = static_cast<int>(i) + 1;
    if (i == 0) {
      in.size = m.input_size;
      in.crc32 = m.input_crc32;
    } else {
      in.crc32 = detail::FileCrc32(in.path, &in.size);
    }
    in.vertical = VerticalDatumName(info.input.vertical);
    in.global = info.global;
    in.west = info.extent.west;
    in.south = info.extent.south;
    in.east = info.extent.east;
    in.north = info.extent.north;
    m.global = m.global || info.global;
    m.west = std::min(m.west, in.west);
    m.south = std::min(m.south, in.south);
    m.east = std::max(m.east, in.east);
    m.north = std::max(m.north, in.north);
    inputs.push_back({{"crc32", in.crc32}, {"size", in.size}, {"vertical", in.vertical}});
    m.inputs.push_back(std::move(in));
  }
  if (m.global) {  // the coverage of the first global input
    for (const ManifestInput& in : m.inputs) {
      if (!in.global) continue;
      m.west = in.west;
      m.south = in.south;
      m.east = in.east;
      m.north = in.north;
      break;
    }
  } else if (m.east - m.west > 360) {
    m.east = m.west + 360;
  }
  m.vertical = mosaic.imagery() ? "unspecified" : VerticalDatumName(mosaic.options().output_vertical);
  if (const GeoidGrid* g = mosaic.geoid()) {
    m.geoid_path = mosaic.options().geoid_path;
    m.geoid_crc32 = detail::FileCrc32(g->path(), &m.geoid_size);
  }
  ordered_json bo = ordered_json::parse(m.build_options);
  bo["max_level_chosen"] = setup.chosen_level;
  bo["priority"] = MosaicPriorityName(mosaic.options().priority);
  bo["output_vertical"] = m.vertical;
  bo["geoid_crc32"] = m.geoid_crc32;
  bo["inputs"] = inputs;
  if (const auto& e = mosaic.options().raster.extent) {
    bo["extent"] = {e->west, e->south, e->east, e->north};
  }
  m.build_options = bo.dump();

  const std::shared_ptr<const MosaicTileIndex> index = r.index;
  ResampleOptions ro = o.resample;
  ro.threads = 1;
  setup.resample_tile = [&mosaic, &body, &mapping, index, ro](
                            const TileKey& key, const FaceGrid& grid,
                            std::span<const PixelRect> rects, float* out) {
    const std::vector<std::size_t> meeting = index->InputsOf(key);
    ResampleMosaic(mosaic, meeting, body, mapping, grid, ro, out, rects);
  };
  return r;
}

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

}  // namespace

BuildResult BuildPyramid(const RasterMosaic& mosaic, const Body& body, const Mapping& mapping,
                         const PyramidBuildOptions& o) {
  const auto start = Clock::now();
  o.Validate();
  MosaicSetup ms = PrepareMosaicBuild(mosaic, body, mapping, o);
  // One input: its errors say what a single input's do.
  const std::shared_ptr<const RasterSource> only = mosaic.size() == 1 ? mosaic.Acquire(0) : nullptr;
  return detail::RunBuild(only.get(), body, mapping, o, std::move(ms.setup), start);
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
  const nlohmann::json bo = nlohmann::json::parse(old.build_options);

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
  MosaicOptions mo;
  mo.raster.cache_bytes = o.cache_bytes;
  mo.raster.imagery = old.kind == "imagery";
  mo.raster.linear_light = bo.value("linear_light", false);
  if (bo.contains("extent")) {
    const auto& e = bo["extent"];
    mo.raster.extent = Extent{e.at(0).get<double>(), e.at(1).get<double>(), e.at(2).get<double>(),
                              e.at(3).get<double>()};
  }
  mo.priority = ParseMosaicPriority(bo.value("priority", "later")).value_or(MosaicPriority::kLater);
  mo.max_open = o.max_open;
  mo.output_vertical = ParseVerticalDatum(old.vertical).value_or(VerticalDatum::kUnspecified);
  mo.geoid_path = old.geoid_path;
  const std::unique_ptr<RasterMosaic> mosaic = RasterMosaic::Open(all, mo);

  PyramidBuildOptions po;
  po.output = o.pyramid;
  po.store = store->format();
  po.layout = old.format.layout;
  if (!bo.value("max_level_chosen", true)) po.max_level = old.max_level;
  po.imagery = old.kind == "imagery";
  po.elevation_type = po.imagery ? TileDataType::kFloat32 : old.format.type;
  po.encoding = old.format.encoding;
  po.scale = old.format.scale;
  po.offset = old.format.offset;
  const auto filter = ParseResampleFilter(bo.value("filter", "bilinear"));
  po.resample.filter = filter.value_or(ResampleFilter::kBilinear);
  po.resample.max_supersample = bo.value("max_supersample", po.resample.max_supersample);
  po.resample.max_coordinate_error =
      bo.value("max_coordinate_error", po.resample.max_coordinate_error);
  po.threads = o.threads;
  po.memory_budget = o.memory_budget;
  po.progress = o.progress;
  po.force = true;  // the result replaces the pyramid
  po.Validate();
  MosaicSetup ms = PrepareMosaicBuild(*mosaic, body, mapping, po);
  detail::BuildSetup& setup = ms.setup;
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
    BuildResult br = detail::RunBuild(nullptr, body, mapping, po, std::move(setup), start);
    result.manifest = br.manifest;
    result.resampled = br.manifest.levels.back().tiles;
    result.tiles_written = br.tiles_written;
    result.timings = br.timings;
    return result;
  }

  // Changed interiors: the deepest tiles the new inputs meet, and their
  // ancestors, where tiles hold the interiors the build used (float32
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
      const auto& t = ms.index->TilesOf(i)[max_level];
      deep.insert(deep.end(), t.begin(), t.end());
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
  const int channels = setup.channels;

  detail::LevelContext context =
      detail::BuildLevelContext(nullptr, body, mapping, po, setup, *writer, staging);
  const bool srgb = context.srgb;
  context.known_interior = [&](const TileKey& key, float* interior) {
    if (Contains(changed[key.level()], key)) return false;
    const std::optional<TileImage> img = old_store.ReadTile(key);
    if (!img) {
      throw InputError("'" + o.pyramid + "' lacks tile " + key.ToString() +
                       " (not a complete pyramid: verify it)");
    }
    detail::InteriorFromTile(format, channels, srgb, *img, interior);
    return true;
  };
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
