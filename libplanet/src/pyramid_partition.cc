// Partitioned builds (docs/cluster.md): the plan that deals units out, a
// partition's own tiles and halo, the state a partition leaves for the
// merge, the merge, and the status of a build's partitions.
//
// Why a partition needs no other partition's work: a tile's bytes depend on
// its own interior and on the B pixels nearest to it of each neighbour's
// interior, at the same level. A partition owns whole subtrees (units) from
// the unit level k down to the maximum level L, and computes, beside its own
// tiles, the ring of tiles adjacent to its region at every level (the halo):
// resampled in full at L, mipped above from whichever of their children it
// has. A halo pixel within B of the region at level k depends on the pixels
// within B 2^(l - k) of the region at level l, which is at most N at L
// (MaxPartitionDepth): inside the ring, which is exact at L. So every pixel
// a stored tile's border copies is the one the single-process build has.
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "planet/image_io.h"
#include "planet/pyramid.h"
#include "planet/raster.h"
#include "atomic_file.h"
#include "parallel.h"
#include "build_record.h"
#include "pyramid_build.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using ordered_json = nlohmann::ordered_json;

static_assert(std::endian::native == std::endian::little,
              "partition state files hold little-endian numbers");

constexpr const char* kDoneName = "done.json";
constexpr const char* kInteriorsName = "interiors.bin";
constexpr const char* kRangesName = "ranges.bin";
constexpr char kInteriorsMagic[8] = {'P', 'L', 'A', 'N', 'E', 'T', 'I', '1'};
constexpr char kRangesMagic[8] = {'P', 'L', 'A', 'N', 'E', 'T', 'R', '1'};
constexpr int kUnitsPerPartition = 8;  // the plan's aim, for balance

std::string PartitionName(int index, int count) {
  return std::to_string(index) + "-of-" + std::to_string(count);
}

fs::path PartitionDir(const std::string& output, int index, int count) {
  return fs::path(PartitionsPath(output)) / PartitionName(index, count);
}

// "I-of-N" -> (I, N); nullopt for any other name.
std::optional<std::pair<int, int>> ParsePartitionName(const std::string& name) {
  const auto dash = name.find("-of-");
  if (dash == std::string::npos) return std::nullopt;
  int i = 0, n = 0;
  const char* a = name.data();
  const char* mid = a + dash;
  const char* end = a + name.size();
  auto r1 = std::from_chars(a, mid, i);
  auto r2 = std::from_chars(mid + 4, end, n);
  if (r1.ec != std::errc() || r1.ptr != mid || r2.ec != std::errc() || r2.ptr != end) {
    return std::nullopt;
  }
  if (n < 1 || i < 1 || i > n) return std::nullopt;
  return std::pair{i, n};
}

// The slice of the sorted `tiles` whose ids lie in [lo, hi].
std::pair<std::size_t, std::size_t> IdSlice(const std::vector<TileKey>& tiles, std::uint64_t lo,
                                            std::uint64_t hi) {
  const auto b = std::lower_bound(tiles.begin(), tiles.end(), lo,
                                  [](const TileKey& t, std::uint64_t id) { return t.id() < id; });
  const auto e = std::upper_bound(b, tiles.end(), hi,
                                  [](std::uint64_t id, const TileKey& t) { return id < t.id(); });
  return {static_cast<std::size_t>(b - tiles.begin()), static_cast<std::size_t>(e - tiles.begin())};
}


// Reads a state file, throwing a message that names it when it is short.
class StateReader {
 public:
  explicit StateReader(fs::path path) : path_(std::move(path)), in_(path_, std::ios::binary) {
    if (!in_) throw std::runtime_error("cannot read '" + path_.string() + "'");
  }
  void Read(void* data, std::size_t n) {
    in_.read(static_cast<char*>(data), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(in_.gcount()) != n) Damaged("it ends early");
  }
  template <typename T>
  T Get() {
    T value;
    Read(&value, sizeof value);
    return value;
  }
  void ExpectMagic(const char (&magic)[8]) {
    char got[8];
    Read(got, sizeof got);
    if (std::memcmp(got, magic, sizeof got) != 0) Damaged("it is not a partition state file");
  }
  [[noreturn]] void Damaged(const std::string& why) const {
    throw std::runtime_error("partition state '" + path_.string() + "' is damaged (" + why +
                             "): run that partition again after removing its directory");
  }

 private:
  fs::path path_;
  std::ifstream in_;
};

// The halo of a partition at `level`: the tiles of `tiles` (that level's
// tiles, sorted) adjacent to the region of the units, not in it. The units'
// ids span [lo, hi]; an existing tile is in the region exactly when its id
// lies there (units are a contiguous run of the unit level's tiles, and
// every existing tile's ancestor at the unit level exists).
std::vector<TileKey> Halo(const std::vector<TileKey>& units, int unit_level, int level,
                          const std::vector<TileKey>& tiles, std::uint64_t lo, std::uint64_t hi) {
  std::vector<TileKey> halo;
  const std::uint32_t side = std::uint32_t{1} << (level - unit_level);
  auto consider = [&](const TileKey& position) {
    for (const TileKey& nb : position.AllNeighbors()) {
      const std::uint64_t id = nb.id();
      if (id >= lo && id <= hi) continue;
      if (std::binary_search(tiles.begin(), tiles.end(), nb)) halo.push_back(nb);
    }
  };
  for (const TileKey& u : units) {
    // The positions along the unit's edges at `level`, present or not: the
    // region's outline, wherever tiles are missing inside it.
    const std::uint32_t x0 = u.x() * side, y0 = u.y() * side;
    for (std::uint32_t i = 0; i < side; ++i) {
      consider(TileKey(u.face(), level, x0 + i, y0));
      if (side > 1) consider(TileKey(u.face(), level, x0 + i, y0 + side - 1));
    }
    for (std::uint32_t j = 1; j + 1 < side; ++j) {
      consider(TileKey(u.face(), level, x0, y0 + j));
      consider(TileKey(u.face(), level, x0 + side - 1, y0 + j));
    }
  }
  std::sort(halo.begin(), halo.end());
  halo.erase(std::unique(halo.begin(), halo.end()), halo.end());
  return halo;
}

// What a finished partition says about itself (its done marker).
struct DoneMarker {
  int partition = 0, partitions = 0, unit_level = 0;
  std::uint64_t first_unit = 0, units = 0, tiles = 0, halo_tiles = 0;
  int channels = 1;
  bool alpha = false;
  // Kept in their key order: the merged manifest must be the single build's.
  ordered_json build, manifest;

  std::string ToJson() const {
    ordered_json j;
    j["format"] = "planet-partition";
    j["version"] = 1;
    j["partition"] = partition;
    j["partitions"] = partitions;
    j["unit_level"] = unit_level;
    j["first_unit"] = first_unit;
    j["units"] = units;
    j["tiles"] = tiles;
    j["halo_tiles"] = halo_tiles;
    j["channels"] = channels;
    j["alpha"] = alpha;
    j["build"] = build;
    j["manifest"] = manifest;
    return j.dump(2) + "\n";
  }
  static std::optional<DoneMarker> Read(const fs::path& path) {
    if (!fs::exists(path)) return std::nullopt;
    DoneMarker d;
    try {
      const ordered_json j = ordered_json::parse(detail::ReadTextFile(path));
      if (j.at("format") != "planet-partition" || j.at("version") != 1) {
        throw std::runtime_error("'" + path.string() + "' is not a partition's done marker");
      }
      d.partition = j.at("partition").get<int>();
      d.partitions = j.at("partitions").get<int>();
      d.unit_level = j.at("unit_level").get<int>();
      d.first_unit = j.at("first_unit").get<std::uint64_t>();
      d.units = j.at("units").get<std::uint64_t>();
      d.tiles = j.at("tiles").get<std::uint64_t>();
      d.halo_tiles = j.at("halo_tiles").get<std::uint64_t>();
      d.channels = j.at("channels").get<int>();
      d.alpha = j.at("alpha").get<bool>();
      d.build = j.at("build");
      d.manifest = j.at("manifest");
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error("'" + path.string() + "' is not a valid done marker (" +
                               e.what() + ")");
    }
    return d;
  }
};

// Saves the interiors of the stored keys of `work` from `interiors` (null
// only when `work` has no keys).
void SaveInteriors(const fs::path& path, const detail::LevelWork& work,
                   const detail::InteriorStore* interiors, int tile_size, int channels) {
  internal::AtomicFile out(fs::path(path).string());
  std::uint64_t count = 0;
  for (std::size_t k = 0; k < work.keys->size(); ++k) count += work.stores(k);
  out.Write(kInteriorsMagic, sizeof kInteriorsMagic);
  out.Put(static_cast<std::uint32_t>(work.level));
  out.Put(static_cast<std::uint32_t>(tile_size));
  out.Put(static_cast<std::uint32_t>(channels));
  out.Put(std::uint32_t{0});
  out.Put(count);
  std::vector<float> data(static_cast<std::size_t>(tile_size) * tile_size * channels);
  std::vector<char> packed(ZSTD_compressBound(data.size() * sizeof(float)));
  for (std::size_t k = 0; k < work.keys->size(); ++k) {
    if (!work.stores(k)) continue;
    interiors->Read(k, data.data());
    const std::size_t len =
        ZSTD_compress(packed.data(), packed.size(), data.data(), data.size() * sizeof(float), 1);
    if (ZSTD_isError(len)) throw std::runtime_error("zstd: compression failed");
    out.Put((*work.keys)[k].id());
    out.Put(static_cast<std::uint64_t>(len));
    out.Write(packed.data(), len);
  }
  out.Commit();
}

// Reads a partition's interiors into `store`, at slots keys.size() on,
// appending their keys (which must follow `keys`' last in id order).
void LoadInteriors(const fs::path& path, int level, int tile_size, int channels,
                   detail::InteriorStore& store, std::vector<TileKey>& keys) {
  StateReader in(path);
  in.ExpectMagic(kInteriorsMagic);
  if (in.Get<std::uint32_t>() != static_cast<std::uint32_t>(level) ||
      in.Get<std::uint32_t>() != static_cast<std::uint32_t>(tile_size) ||
      in.Get<std::uint32_t>() != static_cast<std::uint32_t>(channels)) {
    in.Damaged("its level, tile size or channels differ from the done marker's");
  }
  (void)in.Get<std::uint32_t>();
  const auto count = in.Get<std::uint64_t>();
  std::vector<float> data(store.floats());
  std::vector<char> packed;
  for (std::uint64_t t = 0; t < count; ++t) {
    const auto id = in.Get<std::uint64_t>();
    const auto len = in.Get<std::uint64_t>();
    if (!TileKey::IsValidId(id) || TileKey::FromId(id).level() != level ||
        (!keys.empty() && keys.back().id() >= id) || len > ZSTD_compressBound(data.size() * 4)) {
      in.Damaged("tile " + std::to_string(t) + " is out of order or invalid");
    }
    packed.resize(len);
    in.Read(packed.data(), len);
    const std::size_t got =
        ZSTD_decompress(data.data(), data.size() * sizeof(float), packed.data(), len);
    if (ZSTD_isError(got) || got != data.size() * sizeof(float)) {
      in.Damaged("tile " + TileKey::FromId(id).ToString() + " does not decompress");
    }
    store.Write(keys.size(), data.data());
    keys.push_back(TileKey::FromId(id));
  }
}

void SaveRanges(const fs::path& path, const std::vector<std::pair<TileKey, TileValueRange>>& r) {
  internal::AtomicFile out(fs::path(path).string());
  out.Write(kRangesMagic, sizeof kRangesMagic);
  out.Put(static_cast<std::uint64_t>(r.size()));
  for (const auto& [key, range] : r) {
    out.Put(key.id());
    out.Put(range.min);
    out.Put(range.max);
  }
  out.Commit();
}

void LoadRanges(const fs::path& path, std::vector<std::pair<TileKey, TileValueRange>>& r) {
  StateReader in(path);
  in.ExpectMagic(kRangesMagic);
  const auto count = in.Get<std::uint64_t>();
  for (std::uint64_t t = 0; t < count; ++t) {
    const auto id = in.Get<std::uint64_t>();
    TileValueRange range;
    range.min = in.Get<float>();
    range.max = in.Get<float>();
    if (!TileKey::IsValidId(id)) in.Damaged("an invalid tile id");
    r.emplace_back(TileKey::FromId(id), range);
  }
}

// The staged build options are everyone's: written once, compared by all.
void CheckStagedOptions(const fs::path& staging, const std::string& build_options,
                        const std::string& output) {
  const fs::path path = staging / detail::kBuildOptionsName;
  if (!fs::exists(path)) internal::WriteAtomically(path.string(), build_options);
  if (!detail::SameBuild(detail::ReadTextFile(path), build_options)) {
    throw std::invalid_argument("'" + staging.string() + "' holds a build of '" + output +
                                "' from another input or with other options: finish that one, "
                                "or remove '" + staging.string() + "' and '" +
                                PartitionsPath(output) + "' to start over");
  }
}

std::string ListOfPartitions(const std::vector<int>& which) {
  std::string s;
  for (std::size_t i = 0; i < which.size() && i < 20; ++i) {
    s += (i ? ", " : "") + std::to_string(which[i]);
  }
  if (which.size() > 20) s += ", ...";
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------
// The plan.

PyramidPartition ParsePartition(std::string_view text) {
  const auto bad = [&](const std::string& why) {
    return std::invalid_argument("partition '" + std::string(text) + "': " + why);
  };
  const auto slash = text.find('/');
  if (slash == std::string_view::npos) throw bad("expected I/N, e.g. 2/8");
  PyramidPartition p;
  const char* a = text.data();
  const char* mid = a + slash;
  const char* end = a + text.size();
  const auto r1 = std::from_chars(a, mid, p.index);
  const auto r2 = std::from_chars(mid + 1, end, p.count);
  if (a == mid || mid + 1 == end || r1.ec != std::errc() || r1.ptr != mid ||
      r2.ec != std::errc() || r2.ptr != end) {
    throw bad("expected I/N with decimal numbers, e.g. 2/8");
  }
  if (p.count < 1 || p.count > PyramidPartition::kMaxPartitions) {
    throw bad("N must lie in [1, " + std::to_string(PyramidPartition::kMaxPartitions) + "]");
  }
  if (p.index < 1 || p.index > p.count) throw bad("I must lie in [1, N]");
  return p;
}

int MaxPartitionDepth(const TileLayout& layout) {
  int depth = 0;
  while (layout.border > 0 &&
         (static_cast<std::int64_t>(layout.border) << (depth + 1)) <= layout.tile_size) {
    ++depth;
  }
  return depth;
}

PartitionPlan PlanPartitions(const std::vector<std::vector<TileKey>>& tiles,
                             const TileLayout& layout, int count, std::optional<int> unit_level) {
  if (tiles.empty()) throw std::invalid_argument("PlanPartitions: no levels");
  if (count < 1 || count > PyramidPartition::kMaxPartitions) {
    throw std::invalid_argument("the partition count must lie in [1, " +
                                std::to_string(PyramidPartition::kMaxPartitions) + "], got " +
                                std::to_string(count));
  }
  const int max_level = static_cast<int>(tiles.size()) - 1;
  const int coarsest = std::max(0, max_level - MaxPartitionDepth(layout));
  PartitionPlan plan;
  plan.count = count;
  if (unit_level) {
    if (*unit_level < coarsest || *unit_level > max_level) {
      throw std::invalid_argument(
          "the unit level must lie in [" + std::to_string(coarsest) + ", " +
          std::to_string(max_level) + "] (tiles of " + std::to_string(layout.tile_size) +
          " pixels with " + std::to_string(layout.border) + "-pixel borders allow subtrees " +
          std::to_string(MaxPartitionDepth(layout)) + " levels deep), got " +
          std::to_string(*unit_level));
    }
    plan.unit_level = *unit_level;
  } else {
    plan.unit_level = max_level;
    for (int l = coarsest; l <= max_level; ++l) {
      if (tiles[l].size() >= static_cast<std::size_t>(kUnitsPerPartition) * count) {
        plan.unit_level = l;
        break;
      }
    }
  }
  const std::vector<TileKey>& units = tiles[plan.unit_level];
  const std::vector<TileKey>& deepest = tiles[max_level];
  // Weights: each unit's tiles at the maximum level (a contiguous id range).
  std::vector<std::uint64_t> weight(units.size());
  std::uint64_t total = 0;
  for (std::size_t u = 0; u < units.size(); ++u) {
    const auto [b, e] = IdSlice(deepest, units[u].id_range_min(), units[u].id_range_max());
    weight[u] = e - b;
    total += weight[u];
  }
  // Unit u goes to the partition its weight's midpoint falls in: runs in id
  // order whose weights are as even as whole units allow.
  plan.first.assign(count + 1, units.size());
  plan.first[0] = 0;
  plan.weight.assign(count, 0);
  std::uint64_t before = 0;
  int p_prev = 0;
  for (std::size_t u = 0; u < units.size(); ++u) {
    int p = 0;
    if (total > 0) {
      p = static_cast<int>(std::min<std::uint64_t>(
          count - 1, static_cast<std::uint64_t>(count) * (2 * before + weight[u]) / (2 * total)));
    }
    for (int q = p_prev + 1; q <= p; ++q) plan.first[q] = u;
    p_prev = std::max(p_prev, p);
    plan.weight[p] += weight[u];
    before += weight[u];
  }
  return plan;
}

int PartitionSetStatus::done_count() const {
  return static_cast<int>(std::count(done.begin(), done.end(), 1));
}

// ---------------------------------------------------------------------------
// A partition.

namespace detail {

BuildResult BuildPartition(const Body& body, const Mapping& mapping,
                           const PyramidBuildOptions& o, BuildSetup setup,
                           Clock::time_point start) {
  const PyramidPartition part = *o.partition;
  BuildResult result;
  result.chosen_level = setup.chosen_level;
  result.manifest = setup.manifest;
  const PyramidManifest& m = result.manifest;
  const std::vector<std::vector<TileKey>>& tiles = setup.tiles;
  const int max_level = setup.max_level;

  const PartitionPlan plan = PlanPartitions(tiles, setup.format.layout, part.count, part.unit_level);
  result.plan = plan;
  const int unit_level = plan.unit_level;
  const std::size_t first = plan.first[part.index - 1], last = plan.first[part.index];

  const fs::path staging(StagingPath(o.output));
  const fs::path dir = PartitionDir(o.output, part.index, part.count);
  if (fs::exists(fs::symlink_status(o.output)) && !o.force) {
    throw std::invalid_argument("output '" + o.output +
                                "' exists: add PyramidBuildOptions::force to build partitions whose "
                                "merge replaces it, or choose another output");
  }
  fs::create_directories(staging);
  fs::create_directories(dir);
  CheckStagedOptions(staging, m.build_options, o.output);

  DoneMarker marker;
  marker.partition = part.index;
  marker.partitions = part.count;
  marker.unit_level = unit_level;
  marker.first_unit = first;
  marker.units = last - first;
  marker.channels = setup.channels;
  marker.alpha = setup.alpha;
  marker.build = ordered_json::parse(m.build_options);
  marker.manifest = ordered_json::parse(m.ToJson());
  const fs::path done_path = dir / kDoneName;
  if (const auto old = DoneMarker::Read(done_path)) {
    if (old->partitions == marker.partitions && old->unit_level == marker.unit_level &&
        old->first_unit == marker.first_unit && old->units == marker.units &&
        old->build == marker.build && old->manifest == marker.manifest) {
      result.already_complete = true;
      result.tiles_skipped = old->tiles;
      result.halo_tiles = old->halo_tiles;
      result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
      return result;
    }
    fs::remove(done_path);  // another plan's: this one redoes the work
  }

  // Own tiles (the units' descendants: one id range per level) and halo,
  // unit level to maximum level.
  std::vector<std::vector<TileKey>> keys(max_level + 1);
  std::vector<detail::LevelWork> levels;
  std::uint64_t own_total = 0;
  if (first < last) {
    const std::vector<TileKey> units(tiles[unit_level].begin() + static_cast<std::ptrdiff_t>(first),
                                     tiles[unit_level].begin() + static_cast<std::ptrdiff_t>(last));
    const std::uint64_t lo = units.front().id_range_min(), hi = units.back().id_range_max();
    for (int level = max_level; level >= unit_level; --level) {
      const auto [b, e] = IdSlice(tiles[level], lo, hi);
      const std::vector<TileKey> halo = Halo(units, unit_level, level, tiles[level], lo, hi);
      std::vector<TileKey>& all = keys[level];
      all.reserve(e - b + halo.size());
      std::merge(tiles[level].begin() + static_cast<std::ptrdiff_t>(b),
                 tiles[level].begin() + static_cast<std::ptrdiff_t>(e), halo.begin(), halo.end(),
                 std::back_inserter(all));
      detail::LevelWork work{level, &all, std::vector<char>(all.size(), 0)};
      for (std::size_t k = 0; k < all.size(); ++k) {
        work.store[k] = all[k].id() >= lo && all[k].id() <= hi;
      }
      own_total += e - b;
      result.halo_tiles += halo.size();
      levels.push_back(std::move(work));
    }
  }

  // Archives: a partition stages its own SQLite file (one writer per
  // file); directories: every partition writes into the shared tree.
  const bool archive = o.store == StoreFormat::kArchive;
  auto writer = archive ? TileWriter::Create(o.store, setup.format, dir.string(), true)
                        : TileWriter::Create(o.store, setup.format, staging.string(), false);
  LevelLoop loop(BuildLevelContext(body, mapping, o, setup, *writer, dir),
                 levels.empty() ? 0 : levels.front().keys->size(), own_total);
  const std::unique_ptr<InteriorStore> unit_interiors = loop.Run(levels, nullptr, nullptr);
  writer.reset();

  // What the merge needs: the unit level's interiors (unless nothing lies
  // above it) and the value ranges, then the marker that says so.
  const auto t0 = Clock::now();
  const int channels = setup.channels;
  if (unit_level > 0) {
    const detail::LevelWork none{unit_level, &keys[unit_level], {}};  // no units
    SaveInteriors(dir / kInteriorsName, levels.empty() ? none : levels.back(),
                  unit_interiors.get(), setup.format.layout.tile_size, channels);
  }
  SaveRanges(dir / kRangesName, loop.ranges());
  marker.tiles = own_total;
  marker.halo_tiles = result.halo_tiles;
  internal::WriteAtomically(done_path.string(), marker.ToJson());

  result.tiles_written = loop.written();
  result.tiles_skipped = loop.skipped();
  result.pixels = own_total * static_cast<std::uint64_t>(setup.format.stored_size()) *
                  setup.format.stored_size();
  result.timings = loop.timings();
  result.timings.write += std::chrono::duration<double>(Clock::now() - t0).count();
  result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace detail

// ---------------------------------------------------------------------------
// The merge.

BuildResult MergePyramidPartitions(const PyramidMergeOptions& o) {
  const auto start = Clock::now();
  if (o.output.empty()) throw std::invalid_argument("no output path");
  if (o.threads < 0) throw std::invalid_argument("PyramidMergeOptions::threads must be at least 1 (0: all cores)");
  BuildResult result;
  const fs::path final_path(o.output), staging(StagingPath(o.output));
  const PartitionedBuildStatus status = ReadPartitionedBuildStatus(o.output);
  if (status.sets.empty()) {
    if (status.finished && !status.staged) {
      // A merge that finished already (it removes the partitions last).
      result.manifest = TileStore::Open(o.output)->manifest();
      result.already_complete = true;
      return result;
    }
    throw std::invalid_argument("no partitions of '" + o.output + "' in '" +
                                PartitionsPath(o.output) +
                                "': build them first (PyramidBuildOptions::partition I/N for I = 1..N)");
  }
  const PartitionSetStatus* set = nullptr;
  if (o.partitions) {
    for (const auto& s : status.sets) {
      if (s.count == *o.partitions) set = &s;
    }
    if (!set) {
      throw std::invalid_argument("no partition of " + std::to_string(*o.partitions) + " of '" +
                                  o.output + "' has run");
    }
  } else if (status.sets.size() > 1) {
    std::string counts;
    for (const auto& s : status.sets) counts += (counts.empty() ? "" : ", ") + std::to_string(s.count);
    throw std::invalid_argument("partitions of '" + o.output + "' were run with " + counts +
                                " partitions: say which to merge (PyramidMergeOptions::partitions N)");
  } else {
    set = &status.sets.front();
  }
  const int count = set->count;
  std::vector<int> missing;
  for (int i = 1; i <= count; ++i) {
    if (!set->done[i - 1]) missing.push_back(i);
  }
  if (!missing.empty()) {
    throw std::invalid_argument(
        std::to_string(missing.size()) + " of " + std::to_string(count) + " partitions of '" +
        o.output + "' are not done (" + ListOfPartitions(missing) +
        "): run them (again) with PyramidBuildOptions::partition I/" + std::to_string(count) + ", then merge");
  }
  std::vector<DoneMarker> markers;
  for (int i = 1; i <= count; ++i) {
    markers.push_back(*DoneMarker::Read(PartitionDir(o.output, i, count) / kDoneName));
  }
  const DoneMarker& first = markers.front();
  std::uint64_t next_unit = 0;
  for (const DoneMarker& d : markers) {
    if (d.partitions != count || d.unit_level != first.unit_level || d.build != first.build ||
        d.manifest != first.manifest || d.channels != first.channels ||
        d.alpha != first.alpha || d.first_unit != next_unit) {
      throw std::invalid_argument("partition " + std::to_string(d.partition) + " of " +
                                  std::to_string(count) + " of '" + o.output +
                                  "' built another input, other options or another plan than "
                                  "partition 1: run it again");
    }
    next_unit += d.units;
  }
  PyramidManifest m = PyramidManifest::FromJson(first.manifest.dump(), "partition 1's manifest");
  m.build_options = first.build.dump();  // in its key order (FromJson's is sorted)
  const int unit_level = first.unit_level;
  if (unit_level > m.max_level || m.levels.size() != static_cast<std::size_t>(m.max_level + 1) ||
      m.levels[unit_level].tiles != next_unit) {
    throw std::invalid_argument("the partitions of '" + o.output + "' hold " +
                                std::to_string(next_unit) + " units, not the unit level's tiles");
  }
  if (status.finished && !status.staged) {
    // Partitions create the staging directory: with none, a merge moved it
    // to the output and died before removing the partitions' state.
    const PyramidManifest done = TileStore::Open(o.output)->manifest();
    if (!detail::SameBuild(done.build_options, m.build_options)) {
      throw std::invalid_argument("output '" + o.output + "' exists, built otherwise, and its "
                                  "partitions' staged tiles are gone: run the partitions again");
    }
    fs::remove_all(PartitionsPath(o.output));
    result.manifest = done;
    result.already_complete = true;
    return result;
  }
  if (status.finished && !o.force) {
    throw std::invalid_argument("output '" + o.output +
                                "' exists: add PyramidMergeOptions::force to replace it with the merged "
                                "pyramid");
  }
  fs::create_directories(staging);
  CheckStagedOptions(staging, m.build_options, o.output);

  const std::string store_name = first.build.value("store", "directory");
  const StoreFormat store =
      store_name == "archive" ? StoreFormat::kArchive : StoreFormat::kDirectory;
  auto writer = TileWriter::Create(store, m.format, staging.string(), true);
  for (int i = 1; i <= count; ++i) writer->Import(PartitionDir(o.output, i, count).string());

  // Every stored tile has a range: the counts must agree with the markers,
  // and each partition's first and last tile be staged (a cheap check that
  // the staged tiles are still there; the full check is `verify`).
  std::vector<std::pair<TileKey, TileValueRange>> ranges;
  for (int i = 1; i <= count; ++i) {
    const std::size_t before = ranges.size();
    LoadRanges(PartitionDir(o.output, i, count) / kRangesName, ranges);
    const DoneMarker& d = markers[i - 1];
    if (ranges.size() - before != d.tiles) {
      throw std::runtime_error("partition " + std::to_string(i) + " of " + std::to_string(count) +
                               " of '" + o.output + "' lists " +
                               std::to_string(ranges.size() - before) + " tiles, its marker " +
                               std::to_string(d.tiles) + ": run it again");
    }
    for (const std::size_t k : {before, ranges.size() - 1}) {
      if (d.tiles > 0 && !writer->Has(ranges[k].first)) {
        throw std::invalid_argument("tile " + ranges[k].first.ToString() + " of partition " +
                                    std::to_string(i) + " of " + std::to_string(count) +
                                    " is not staged in '" + staging.string() +
                                    "' any more: remove '" + PartitionsPath(o.output) +
                                    "' and run the partitions again");
      }
    }
  }
  const int n = m.format.layout.tile_size;
  const int threads = internal::WorkerThreads(o.threads);
  detail::LevelContext context;
  context.format = m.format;
  context.channels = first.channels;
  context.alpha = first.alpha;
  context.srgb = m.srgb;
  context.writer = writer.get();
  context.threads = threads;
  context.memory_budget = o.memory_budget;
  context.temp_dir = staging;
  context.progress = o.progress;
  std::uint64_t above = 0;
  for (int l = 0; l < unit_level; ++l) above += m.levels[l].tiles;
  detail::LevelLoop loop(std::move(context), 0, above);
  if (unit_level > 0) {
    // The unit level's interiors, in id order (partition after partition),
    // and the tile sets above: their parents, level by level.
    std::vector<std::vector<TileKey>> keys(unit_level + 1);
    auto interiors = std::make_unique<detail::InteriorStore>(
        next_unit, static_cast<std::size_t>(n) * n * first.channels, o.memory_budget, staging);
    for (int i = 1; i <= count; ++i) {
      LoadInteriors(PartitionDir(o.output, i, count) / kInteriorsName, unit_level, n,
                    first.channels, *interiors, keys[unit_level]);
    }
    if (keys[unit_level].size() != next_unit) {
      throw std::runtime_error("the partitions of '" + o.output + "' saved " +
                               std::to_string(keys[unit_level].size()) + " of " +
                               std::to_string(next_unit) + " unit interiors");
    }
    std::vector<detail::LevelWork> levels;
    for (int l = unit_level - 1; l >= 0; --l) {
      for (const TileKey& t : keys[l + 1]) {
        const TileKey p = t.parent();
        if (keys[l].empty() || !(keys[l].back() == p)) keys[l].push_back(p);
      }
      levels.push_back({l, &keys[l], {}});
    }
    loop.Run(levels, &keys[unit_level], std::move(interiors));
  }
  ranges.insert(ranges.end(), loop.ranges().begin(), loop.ranges().end());
  const double finish = detail::FinishPyramid(m, *writer, ranges, o.output);
  writer.reset();
  fs::remove_all(PartitionsPath(o.output));

  result.manifest = m;
  result.tiles_written = loop.written();
  result.tiles_skipped = loop.skipped();
  result.pixels = m.total_tiles() * static_cast<std::uint64_t>(m.format.stored_size()) *
                  m.format.stored_size();
  result.timings = loop.timings();
  result.timings.write += finish;
  result.timings.wall = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

// ---------------------------------------------------------------------------
// Status.

PartitionedBuildStatus ReadPartitionedBuildStatus(const std::string& output) {
  PartitionedBuildStatus status;
  std::error_code ec;
  status.finished = fs::exists(fs::symlink_status(output, ec));
  status.staged = fs::is_directory(StagingPath(output), ec);
  const fs::path root(PartitionsPath(output));
  if (!fs::is_directory(root, ec)) return status;
  std::map<int, PartitionSetStatus> sets;
  for (const auto& e : fs::directory_iterator(root)) {
    if (!e.is_directory()) continue;
    const auto parsed = ParsePartitionName(e.path().filename().string());
    if (!parsed) continue;
    const auto [index, count] = *parsed;
    PartitionSetStatus& s = sets[count];
    s.count = count;
    s.started.resize(count, 0);
    s.done.resize(count, 0);
    s.started[index - 1] = 1;
    s.done[index - 1] = fs::exists(e.path() / kDoneName) ? 1 : 0;
  }
  for (auto& [count, s] : sets) status.sets.push_back(std::move(s));
  return status;
}

}  // namespace planet
