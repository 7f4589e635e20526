// The level loop of every build (pyramid_build.h, LevelLoop): resample the
// deepest level, box-filter each level into the next, fill borders from the
// neighbours' edge strips, encode and write; and how tiles hold the
// interiors a build used (TilesHoldInteriors, RoundToStored,
// InteriorFromTile).
#include "planet/pyramid.h"


#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <mutex>
#include <optional>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

#include "planet/image_io.h"
#include "mip.h"
#include "parallel.h"
#include "pyramid_build.h"
#include "pyramid_sample.h"
#include "srgb.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
using Clock = std::chrono::steady_clock;

using internal::ParallelFor;

// Seconds, summed over threads, of one phase.
struct PhaseClock {
  std::atomic<std::int64_t> ns{0};
  void Add(Clock::time_point since) {
    ns += std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - since).count();
  }
  double seconds() const { return static_cast<double>(ns.load()) * 1e-9; }
};

// Index of `key` in the sorted `tiles`, or -1.
std::ptrdiff_t IndexOf(const std::vector<TileKey>& tiles, const TileKey& key) {
  const auto it = std::lower_bound(tiles.begin(), tiles.end(), key);
  if (it == tiles.end() || !(*it == key)) return -1;
  return it - tiles.begin();
}

// A tile's edge strips: every pixel a neighbour's border can copy lies
// within `b` pixels of an edge of its interior (BorderSourcePixel lands at
// the border pixel's depth from the shared edge, or on a face edge past a
// cube corner). Layout: top b rows, bottom b rows (n pixels each), then
// left b columns and right b columns (b pixels per row, n rows each).
struct EdgeLayout {
  int n, b, channels;
  std::size_t floats() const { return static_cast<std::size_t>(4) * b * n * channels; }
  void Pack(const float* interior, float* out) const {
    const std::size_t row = static_cast<std::size_t>(n) * channels;
    for (int y = 0; y < b; ++y) {
      std::memcpy(out + y * row, interior + y * row, row * sizeof(float));
      std::memcpy(out + (b + y) * row, interior + (n - b + y) * row, row * sizeof(float));
    }
    float* left = out + 2 * b * row;
    float* right = left + static_cast<std::size_t>(n) * b * channels;
    const std::size_t strip = static_cast<std::size_t>(b) * channels;
    for (int y = 0; y < n; ++y) {
      std::memcpy(left + y * strip, interior + y * row, strip * sizeof(float));
      std::memcpy(right + y * strip, interior + y * row + (n - b) * channels, strip * sizeof(float));
    }
  }
  // Interior pixel (x, y) in packed edges, or null if it is not on a strip.
  const float* Pixel(const float* edges, int x, int y) const {
    const std::size_t row = static_cast<std::size_t>(n) * channels;
    if (y < b) return edges + y * row + x * channels;
    if (y >= n - b) return edges + (b + y - (n - b)) * row + x * channels;
    const float* left = edges + 2 * b * row;
    if (x < b) return left + (static_cast<std::size_t>(y) * b + x) * channels;
    const float* right = left + static_cast<std::size_t>(n) * b * channels;
    if (x >= n - b) return right + (static_cast<std::size_t>(y) * b + x - (n - b)) * channels;
    return nullptr;
  }
};

// The next coarser level's interiors (and their edge strips), assembled as
// the children come, in any order and from many threads: a parent is
// stored once its last child present is in. Only the parents being
// assembled are in memory beside the stores.
class ParentLevel {
 public:
  ParentLevel(const std::vector<TileKey>& children, const std::vector<TileKey>& parents, int n,
              int channels, bool alpha, const EdgeLayout& edges, std::size_t budget,
              const fs::path& dir)
      : parents_(parents), n_(n), channels_(channels), alpha_(alpha), layout_(edges),
        interiors_(std::make_unique<detail::InteriorStore>(
            parents.size(), static_cast<std::size_t>(n) * n * channels, budget, dir)),
        edges_(std::make_unique<detail::InteriorStore>(parents.size(), edges.floats(), budget, dir)),
        parent_of_(children.size()),
        children_left_(parents.size(), 0) {
    for (std::size_t k = 0; k < children.size(); ++k) {
      parent_of_[k] = IndexOf(parents, children[k].parent());
      if (parent_of_[k] >= 0) ++children_left_[static_cast<std::size_t>(parent_of_[k])];
    }
    for (std::size_t p = 0; p < parents.size(); ++p) {
      if (children_left_[p] == 0) childless_.push_back(p);
    }
  }

  // Whether child k has a parent here (else Add ignores it).
  bool HasParent(std::size_t k) const { return parent_of_[k] >= 0; }

  // Box-filters child k's interior into its parent's quarter; stores the
  // parent when it is complete. `edges` is scratch of edge-strip size.
  void Add(std::size_t k, const TileKey& key, const float* child, std::vector<float>& edges) {
    if (parent_of_[k] < 0) return;
    const auto parent = static_cast<std::size_t>(parent_of_[k]);
    float* out = nullptr;
    {
      std::lock_guard lock(mutex_);
      auto [it, fresh] = assembling_.try_emplace(parent);
      if (fresh) {
        if (!spare_.empty()) {
          it->second = std::move(spare_.back());
          spare_.pop_back();
        }
        it->second.assign(interiors_->floats(), kNaN);
      }
      out = it->second.data();  // stays put: never resized while assembling
    }
    const TileKey& p = parents_[parent];
    detail::MipQuarter(child, out, n_, channels_, alpha_, static_cast<int>(key.x() - 2 * p.x()) * (n_ / 2),
               static_cast<int>(key.y() - 2 * p.y()) * (n_ / 2));
    std::vector<float> done;
    {
      std::lock_guard lock(mutex_);
      if (--children_left_[parent] == 0) {
        auto it = assembling_.find(parent);
        done = std::move(it->second);
        assembling_.erase(it);
      }
    }
    if (done.empty()) return;
    Store(parent, done.data(), edges);
    std::lock_guard lock(mutex_);
    spare_.push_back(std::move(done));
  }

  // Stores the parents without a child (no data throughout) and hands over
  // the interiors and edge strips; call once, after every Add.
  std::pair<std::unique_ptr<detail::InteriorStore>, std::unique_ptr<detail::InteriorStore>>
  Finish(std::vector<float>& edges) {
    std::vector<float> empty;
    if (!childless_.empty()) empty.assign(interiors_->floats(), kNaN);
    for (const std::size_t p : childless_) Store(p, empty.data(), edges);
    return {std::move(interiors_), std::move(edges_)};
  }

 private:
  void Store(std::size_t parent, const float* interior, std::vector<float>& edges) {
    interiors_->Write(parent, interior);
    layout_.Pack(interior, edges.data());
    edges_->Write(parent, edges.data());
  }

  const std::vector<TileKey>& parents_;
  int n_, channels_;
  bool alpha_;
  EdgeLayout layout_;
  std::unique_ptr<detail::InteriorStore> interiors_, edges_;
  std::vector<std::ptrdiff_t> parent_of_;   // per child: its parent's index, -1: none
  std::vector<int> children_left_;          // per parent
  std::vector<std::size_t> childless_;      // parents without a child present
  std::mutex mutex_;
  std::unordered_map<std::size_t, std::vector<float>> assembling_;
  std::vector<std::vector<float>> spare_;
};

using detail::LinearToSrgb;
using detail::SrgbToLinear;

}  // namespace

namespace detail {

LevelContext BuildLevelContext(const Body& body, const Mapping& mapping,
                               const PyramidBuildOptions& o, const BuildSetup& setup,
                               TileWriter& writer, const fs::path& temp_dir) {
  LevelContext context;
  context.mosaic = setup.mosaic;
  context.index = setup.index.get();
  context.body = &body;
  context.mapping = &mapping;
  context.resample = o.resample;
  context.format = setup.format;
  context.channels = setup.channels;
  context.alpha = setup.alpha;
  context.srgb = setup.manifest.srgb;
  context.writer = &writer;
  context.threads = internal::WorkerThreads(o.threads);
  context.memory_budget = o.memory_budget;
  context.temp_dir = temp_dir;
  context.progress = o.progress;
  return context;
}

struct LevelLoop::Clocks {
  PhaseClock resample, mip, borders, encode, write;
};

LevelLoop::LevelLoop(LevelContext context, std::uint64_t to_resample, std::uint64_t to_store)
    : c_(std::move(context)), clocks_(std::make_shared<Clocks>()) {
  progress_.to_resample = to_resample;
  progress_.total = to_store;
}

void LevelLoop::ResampleInterior(const TileKey& key, std::span<const PixelRect> rects,
                                 float* out) const {
  const int n = c_.format.layout.tile_size;
  const double step = 1.0 / (static_cast<double>(n) * key.tiles_per_side());
  const FaceGrid grid{key.face(), key.x() * n * step, key.y() * n * step, step, n, n};
  ResampleOptions one_thread = c_.resample;
  one_thread.threads = 1;
  const std::vector<std::size_t> inputs = c_.index->InputsOf(key);
  ResampleMosaic(*c_.mosaic, inputs, *c_.body, *c_.mapping, grid, one_thread, out, rects);
}

bool LevelLoop::KnownInterior(const TileKey& key, float* out) const {
  if (!c_.known) return false;
  const auto& changed = (*c_.known->changed)[key.level()];
  if (std::binary_search(changed.begin(), changed.end(), key)) return false;
  const std::optional<TileImage> img = c_.known->store->ReadTile(key);
  if (!img) {
    throw InputError("'" + c_.known->name + "' lacks tile " + key.ToString() +
                     " (not a complete pyramid: verify it)");
  }
  InteriorFromTile(c_.format, c_.channels, c_.srgb, *img, out);
  return true;
}

BuildTimings LevelLoop::timings() const {
  return {clocks_->resample.seconds(), clocks_->mip.seconds(), clocks_->borders.seconds(),
          clocks_->encode.seconds(), clocks_->write.seconds(), 0};
}

std::unique_ptr<InteriorStore> LevelLoop::Run(const std::vector<LevelWork>& levels,
                                              const std::vector<TileKey>* finer_keys,
                                              std::unique_ptr<InteriorStore> finer) {
  if (levels.empty()) return finer;
  const TileFormat& format = c_.format;
  const int n = format.layout.tile_size, b = format.layout.border, size = format.stored_size();
  const int channels = c_.channels;
  const bool imagery = format.type == TileDataType::kRgba8;
  const int threads = std::max(1, c_.threads);
  TileWriter& writer = *c_.writer;
  Clocks& clk = *clocks_;
  std::mutex progress_mutex;
  std::atomic<std::uint64_t> written{0}, skipped{0};
  const std::size_t interior_floats = static_cast<std::size_t>(n) * n * channels;
  // Tiles that hold their interiors as the build uses them (float32
  // exactly; int16 and alpha-less imagery rounded to their stored codes
  // before they feed borders and coarser levels): a tile read back is the
  // interior the build used, so a resume and an add read tiles back instead
  // of resampling them again.
  const bool lossless = TilesHoldInteriors(format, channels);
  // Elevation: rounded where resampled or assembled (tiles read back are
  // rounded already). Imagery is rounded where every interior is final,
  // with its RGBA8 codes kept for the encoding (see below).
  auto round_to_stored = [&](std::span<float> values) {
    if (lossless && !imagery) RoundToStoredValues(format, values);
  };
  auto report = [&](bool resampled) {
    if (!c_.progress) return;
    std::lock_guard lock(progress_mutex);
    if (resampled) {
      ++progress_.resampled;
    } else {
      ++progress_.done;
      progress_.skipped = skipped_ + skipped;
    }
    c_.progress(progress_);
  };

  // Per-worker scratch, reused (first touches of fresh memory are slow).
  struct Scratch {
    std::vector<float> interior, child, tile, edges;
    // Imagery that tiles hold exactly: the interior's RGBA8 codes (n x n x 4)
    // and the stored tile's (size x size x 4).
    std::vector<std::uint8_t> codes, rgba;
    // Edge strips of the tile in hand's neighbours (at most 8), buffers
    // reused.
    struct Neighbour {
      TileKey key;
      const float* data = nullptr;  // null: no such tile
      std::vector<float> buffer;
    };
    std::array<Neighbour, 9> neighbours;
    int neighbour_count = 0;
  };
  const EdgeLayout edge_layout{n, b, channels};
  std::vector<Scratch> scratch(threads);
  for (Scratch& s : scratch) {
    s.interior.resize(interior_floats);
    s.tile.resize(static_cast<std::size_t>(size) * size * channels);
    s.edges.resize(edge_layout.floats());
    if (imagery && lossless) {
      s.codes.resize(static_cast<std::size_t>(n) * n * 4);
      s.rgba.resize(static_cast<std::size_t>(size) * size * 4);
    }
  }
  // The pixels of a tile's interior that neighbours' borders copy (its
  // edge strips), as rectangles of its grid.
  const PixelRect edge_rects[] = {{0, 0, n, b}, {0, n - b, n, n}, {0, b, b, n - b}, {n - b, b, n, n - b}};
  // A resume: the interior of a complete staged float32 tile, decoded into
  // s.interior; false where there is none or it does not decode.
  auto staged_interior = [&](const TileKey& key, Scratch& s) {
    if (!lossless || !writer.Has(key)) return false;
    const auto bytes = writer.ReadStaged(key);
    if (!bytes) return false;
    try {
      const TileImage img = DecodeTile(format, *bytes, "staged tile " + key.ToString());
      InteriorFromTile(format, channels, c_.srgb, img, s.interior.data());
      return true;
    } catch (const InputError&) {
      return false;
    }
  };

  // The first level's edge strips (what borders copy) and, unless it is
  // resampled, its interiors.
  std::unique_ptr<InteriorStore> interiors, edges;
  const bool resampling = !finer;
  // Tiles a resume must write again although the staging area has them.
  std::vector<char> rewrite(levels.front().keys->size(), 0);
  if (resampling) {
    // Every tile's edge strips alone first (ResamplePixels: the very bits
    // its whole resampling gives them), so that each tile can then be
    // resampled, bordered, encoded and mipped in one go: the resampled
    // level's interiors are never stored.
    const std::vector<TileKey>& keys = *levels.front().keys;
    edges = std::make_unique<InteriorStore>(keys.size(), edge_layout.floats(), c_.memory_budget,
                                            c_.temp_dir);
    ParallelFor(keys.size(), threads, [&](std::size_t k, int w) {
      Scratch& s = scratch[w];
      const TileKey& key = keys[k];
      const auto t0 = Clock::now();
      if (KnownInterior(key, s.interior.data())) {
        // kept as it is (add): the interior is known
      } else if (!staged_interior(key, s)) {
        if (lossless && writer.Has(key)) rewrite[k] = 1;  // unreadable: make it again
        ResampleInterior(key, edge_rects, s.interior.data());
      }
      edge_layout.Pack(s.interior.data(), s.edges.data());
      // What borders copy: the edge strips as stored.
      if (lossless) RoundToStored(format, channels, c_.srgb, s.edges);
      edges->Write(k, s.edges.data());
      clk.resample.Add(t0);
    });
  } else {
    // The first level assembled from the finer interiors given.
    ParentLevel first(*finer_keys, *levels.front().keys, n, channels, c_.alpha, edge_layout,
                      c_.memory_budget, c_.temp_dir);
    for (Scratch& s : scratch) s.child.resize(interior_floats);
    ParallelFor(finer_keys->size(), threads, [&](std::size_t k, int w) {
      Scratch& s = scratch[w];
      if (!first.HasParent(k)) return;
      const auto t0 = Clock::now();
      finer->Read(k, s.child.data());
      // A partition's unit level may be assembled, not yet rounded.
      if (lossless) RoundToStored(format, channels, c_.srgb, s.child);
      first.Add(k, (*finer_keys)[k], s.child.data(), s.edges);
      clk.mip.Add(t0);
    });
    std::tie(interiors, edges) = first.Finish(scratch.front().edges);
    finer.reset();
  }

  // Level by level: each tile's interior (resampled, or assembled by the
  // level before) box-filtered into its parent's quarter, bordered from its
  // neighbours' edge strips, encoded and written.
  std::unique_ptr<InteriorStore> last_interiors;
  for (std::size_t li = 0; li < levels.size(); ++li) {
    const LevelWork& work = levels[li];
    const std::vector<TileKey>& keys = *work.keys;
    const bool resampled = resampling && li == 0;
    const bool last = li + 1 == levels.size();
    std::optional<ParentLevel> parents;
    if (!last) {
      parents.emplace(keys, *levels[li + 1].keys, n, channels, c_.alpha, edge_layout,
                      c_.memory_budget, c_.temp_dir);
    }
    // What Run returns: the last level's interiors (stored here only where
    // that level is the resampled one).
    if (last && resampled) {
      last_interiors =
          std::make_unique<InteriorStore>(keys.size(), interior_floats, c_.memory_budget, c_.temp_dir);
    }
    std::vector<TileValueRange> level_ranges(keys.size());
    ParallelFor(keys.size(), threads, [&](std::size_t k, int w) {
      Scratch& s = scratch[w];
      const TileKey& key = keys[k];
      const bool needed = work.stores(k) || last || parents->HasParent(k);
      auto t0 = Clock::now();
      if (resampled) {
        // A halo tile nothing needs beyond its edge strips is not resampled.
        if (needed && KnownInterior(key, s.interior.data())) {
          // kept as it is (add): the interior is known
        } else if (needed && (rewrite[k] || !staged_interior(key, s))) {
          ResampleInterior(key, {}, s.interior.data());
          round_to_stored(s.interior);
          clk.resample.Add(t0);
        }
        report(true);
      } else if (needed) {
        interiors->Read(k, s.interior.data());
        round_to_stored(s.interior);  // assembled from the finer level
      }
      if (!needed) return;
      if (lossless && imagery) {
        RoundToRgba8Codes(s.interior, channels, c_.srgb, s.codes.data());
      }
      if (parents) {
        t0 = Clock::now();
        parents->Add(k, key, s.interior.data(), s.edges);
        clk.mip.Add(t0);
      }
      if (last_interiors) last_interiors->Write(k, s.interior.data());
      if (!work.stores(k)) return;
      // The stored tile: the interior, and the border from the neighbours'
      // edge strips.
      t0 = Clock::now();
      std::fill(s.tile.begin(), s.tile.end(), kNaN);
      for (int j = 0; j < n; ++j) {
        std::memcpy(&s.tile[((j + b) * static_cast<std::size_t>(size) + b) * channels],
                    &s.interior[j * static_cast<std::size_t>(n) * channels],
                    sizeof(float) * n * channels);
      }
      s.neighbour_count = 0;
      TileKey last_key = key;
      const float* from_tile = nullptr;
      for (int j = 0; j < size; ++j) {
        const bool inner_row = j >= b && j < n + b;
        for (int i = 0; i < size; i = (inner_row && i == b - 1) ? n + b : i + 1) {
          const BorderSource src = BorderSourcePixel(key, format.layout, i, j);
          if (!(src.source == last_key) || (i == 0 && j == 0)) {
            // The tiles this one copies from (border rows alternate
            // between the left and right ones), looked up once each.
            last_key = src.source;
            int found = 0;
            while (found < s.neighbour_count && !(s.neighbours[found].key == src.source)) ++found;
            if (found == s.neighbour_count) {
              Scratch::Neighbour& nb = s.neighbours[s.neighbour_count++];
              nb.key = src.source;
              const std::ptrdiff_t slot = IndexOf(keys, src.source);
              nb.data = slot >= 0 ? edges->View(static_cast<std::size_t>(slot), nb.buffer) : nullptr;
            }
            from_tile = s.neighbours[found].data;
          }
          if (!from_tile) continue;  // no such tile: no data
          const float* from = edge_layout.Pixel(from_tile, src.x, src.y);
          if (!from) {
            throw std::logic_error("border pixel of " + key.ToString() +
                                   " copies a pixel off its neighbour's edge strips");
          }
          std::memcpy(&s.tile[(j * static_cast<std::size_t>(size) + i) * channels], from,
                      sizeof(float) * channels);
        }
      }
      clk.borders.Add(t0);
      t0 = Clock::now();
      if (!(resampled && rewrite[k]) && writer.Has(key)) {
        if (!imagery) level_ranges[k] = ElevationTileRange(format, s.tile);
        clk.encode.Add(t0);
        ++skipped;
      } else {
        EncodedTile enc;
        if (imagery && lossless) {
          // The interior's codes are those rounding kept; the border's are
          // encoded here.
          const std::size_t cs = static_cast<std::size_t>(channels);
          for (int j = 0; j < size; ++j) {
            const float* row = &s.tile[static_cast<std::size_t>(j) * size * cs];
            std::uint8_t* out = &s.rgba[static_cast<std::size_t>(j) * size * 4];
            if (j < b || j >= n + b) {
              EncodeRgba8(std::span<const float>(row, size * cs), channels, c_.srgb, out);
              continue;
            }
            EncodeRgba8(std::span<const float>(row, b * cs), channels, c_.srgb, out);
            std::memcpy(out + b * 4, &s.codes[static_cast<std::size_t>(j - b) * n * 4],
                        static_cast<std::size_t>(n) * 4);
            EncodeRgba8(std::span<const float>(row + (n + b) * cs, b * cs), channels, c_.srgb,
                        out + (n + b) * 4);
          }
          enc = EncodeImageryTile(format, s.rgba);
        } else if (imagery) {
          const std::vector<std::uint8_t> rgba = EncodeRgba8(s.tile, channels, c_.srgb);
          enc = EncodeImageryTile(format, rgba);
        } else {
          enc = EncodeElevationTile(format, s.tile);
        }
        level_ranges[k] = enc.range;
        clk.encode.Add(t0);
        t0 = Clock::now();
        writer.Put(key, enc);
        clk.write.Add(t0);
        ++written;
      }
      report(false);
    });
    const auto t0 = Clock::now();
    writer.Flush();
    clk.write.Add(t0);
    for (std::size_t k = 0; k < keys.size(); ++k) {
      if (work.stores(k)) ranges_.emplace_back(keys[k], level_ranges[k]);
    }
    if (parents) {
      std::tie(interiors, edges) = parents->Finish(scratch.front().edges);
      if (c_.known) {
        // Tiles whose interiors are known (add): those, not what their
        // children here (some, or none) would assemble.
        const std::vector<TileKey>& up = *levels[li + 1].keys;
        ParallelFor(up.size(), threads, [&](std::size_t k, int w) {
          Scratch& s = scratch[w];
          if (!KnownInterior(up[k], s.interior.data())) return;
          interiors->Write(k, s.interior.data());
          edge_layout.Pack(s.interior.data(), s.edges.data());
          edges->Write(k, s.edges.data());
        });
      }
    } else if (!last_interiors) {
      last_interiors = std::move(interiors);
    }
  }
  written_ += written;
  skipped_ += skipped;
  return last_interiors;
}

bool TilesHoldInteriors(const TileFormat& format, int channels) {
  return format.type != TileDataType::kRgba8 || channels == 1 || channels == 3;
}

void RoundToStored(const TileFormat& format, int channels, bool srgb, std::span<float> interior) {
  if (format.type == TileDataType::kRgba8) {
    RoundToRgba8Codes(interior, channels, srgb);
  } else {
    RoundToStoredValues(format, interior);
  }
}

void InteriorFromTile(const TileFormat& format, int channels, bool srgb, const TileImage& tile,
                      float* interior) {
  const int n = format.layout.tile_size, b = format.layout.border, size = format.stored_size();
  if (format.type != TileDataType::kRgba8) {
    for (int j = 0; j < n; ++j) {
      std::memcpy(interior + static_cast<std::size_t>(j) * n,
                  &tile.values[(j + b) * static_cast<std::size_t>(size) + b], sizeof(float) * n);
    }
    return;
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const float* code = &tile.values[((j + b) * static_cast<std::size_t>(size) + b + i) * 4];
      float* out = interior + (static_cast<std::size_t>(j) * n + i) * channels;
      for (int c = 0; c < channels; ++c) {
        out[c] = code[3] == 0 ? kNaN : Rgba8CodeValue(static_cast<std::uint8_t>(code[c]), srgb);
      }
    }
  }
}

}  // namespace detail

}  // namespace planet
