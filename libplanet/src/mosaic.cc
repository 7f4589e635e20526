// Many input rasters as one: lazily opened inputs, a tile index over their
// footprints, resampling by priority.
#include "planet/mosaic.h"
#include "planet/pyramid.h"

#include "byte_lru.h"
#include "mosaic_run.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace planet {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string Quote(const std::string& s) { return "'" + s + "'"; }

}  // namespace

const char* MosaicPriorityName(MosaicPriority priority) {
  return priority == MosaicPriority::kResolution ? "resolution" : "later";
}

std::optional<MosaicPriority> ParseMosaicPriority(std::string_view name) {
  if (name == "later") return MosaicPriority::kLater;
  if (name == "resolution") return MosaicPriority::kResolution;
  return std::nullopt;
}

struct RasterMosaic::OpenInputs {
  explicit OpenInputs(std::size_t max_open, std::size_t inputs)
      : lru(max_open), closed(inputs) {}
  // Adds the counts of a source of input i that closes.
  void Closed(std::size_t i, const RasterCacheStats& st) {
    std::lock_guard lock(mutex);
    RasterCacheStats& acc = closed[i];
    acc.block_reads += st.block_reads;
    acc.hits += st.hits;
    acc.bytes_read += st.bytes_read;
    acc.peak_bytes = std::max(acc.peak_bytes, st.peak_bytes);
  }
  // Open sources by input, charged one each: max_open of them. A source
  // dropped from it closes when its last user lets go.
  internal::ByteLru<std::size_t, RasterSource> lru;
  std::mutex mutex;
  std::vector<RasterCacheStats> closed;  // per input, of its closed sources
  std::size_t opens = 0, peak = 0;
};

struct RasterMosaic::Sources {
  std::vector<std::shared_ptr<const detail::MosaicRun>> runs;  // by priority
  std::vector<std::shared_ptr<const RasterSource>> rasters;    // of runs of 2 or more; else null
  std::vector<std::size_t> of_input;
};

RasterMosaic::~RasterMosaic() = default;

void RasterMosaic::AddInput(const MosaicInput& in, const RasterSpec& spec) {
  MosaicInputInfo info;
  info.input = in;
  info.spec = spec;
  const RasterSpec& s = info.spec;
  const GeoReference& g = s.geo;
  info.extent = Extent{g.west, g.north - s.height * g.lat_step, g.west + s.width * g.lon_step,
                       g.north};
  info.global = g.PeriodColumns(s.width) > 0 && info.extent.north >= 90 - 1e-9 &&
                info.extent.south <= -90 + 1e-9;
  info.pixel_angle = std::min(g.lat_step, g.lon_step);
  if (!infos_.empty()) {
    const RasterSpec& first = infos_.front().spec;
    if (s.imagery != first.imagery) {
      throw InputError(Quote(in.path) + " is " + (s.imagery ? "imagery" : "elevation") +
                       " but " + Quote(first.path) + " is " +
                       (first.imagery ? "imagery" : "elevation") +
                       ": the inputs of a mosaic must all be of one kind");
    }
    if (s.channels != first.channels) {
      throw InputError(Quote(in.path) + " has " + std::to_string(s.channels) +
                       " channels but " + Quote(first.path) + " has " +
                       std::to_string(first.channels) +
                       ": the inputs of a mosaic must have the same channels");
    }
    if (s.imagery && s.srgb != first.srgb) {
      throw InputError(Quote(in.path) + " and " + Quote(first.path) +
                       " disagree on sRGB colour: the inputs of a mosaic must agree");
    }
  }
  if (s.imagery && in.vertical != VerticalDatum::kUnspecified) {
    throw InputError(Quote(in.path) + " is imagery: a vertical datum applies to elevation only");
  }
  infos_.push_back(std::move(info));
}

void RasterMosaic::Finish() {
  bool needs_geoid = false;
  for (const MosaicInputInfo& info : infos_) {
    needs_geoid = needs_geoid || VerticalShiftSign(info.input.vertical, options_.output_vertical) != 0;
  }
  if (needs_geoid) {
    if (options_.geoid_path.empty()) {
      throw InputError(std::string("converting heights to the ") +
                       VerticalDatumName(options_.output_vertical) +
                       " datum needs a geoid grid (MosaicOptions::geoid_path)");
    }
    geoid_ = GeoidGrid::Open(options_.geoid_path);
  }
  // Ranks: by_priority_ lists inputs from the winner down.
  const std::size_t n = infos_.size();
  by_priority_.resize(n);
  for (std::size_t i = 0; i < n; ++i) by_priority_[i] = n - 1 - i;  // later first
  if (options_.priority == MosaicPriority::kResolution) {
    std::stable_sort(by_priority_.begin(), by_priority_.end(), [&](std::size_t a, std::size_t b) {
      return infos_[a].pixel_angle < infos_[b].pixel_angle;
    });
  }
  rank_.resize(n);
  for (std::size_t r = 0; r < n; ++r) rank_[by_priority_[r]] = r;
  open_ = std::make_shared<OpenInputs>(options_.max_open, n);

  // The sources: runs of inputs on one grid, and the block budgets.
  sources_ = std::make_unique<Sources>();
  Sources& src = *sources_;
  src.of_input.resize(n);
  std::size_t multi = 0;
  for (detail::MosaicRun& run : detail::FindRuns(infos_, by_priority_)) {
    for (const std::size_t i : run.inputs) src.of_input[i] = src.runs.size();
    multi += run.inputs.size() > 1 ? 1 : 0;
    src.runs.push_back(std::make_shared<const detail::MosaicRun>(std::move(run)));
  }
  const std::size_t budget = options_.raster.cache_bytes;
  const std::size_t slots = std::min(options_.max_open, n);
  const std::size_t inputs_budget = multi > 0 ? budget / 2 : budget;
  input_cache_bytes_ = std::max<std::size_t>(std::size_t(1) << 20, inputs_budget / slots);
  src.rasters.resize(src.runs.size());
  for (std::size_t s = 0; s < src.runs.size(); ++s) {
    if (src.runs[s]->inputs.size() < 2) continue;
    src.rasters[s] = detail::MakeRunSource(
        src.runs[s], [this](std::size_t i) { return Acquire(i); },
        std::max<std::size_t>(std::size_t(1) << 20, (budget - inputs_budget) / multi));
  }
}

std::size_t RasterMosaic::source_count() const { return sources_->runs.size(); }

std::size_t RasterMosaic::source_of(std::size_t i) const { return sources_->of_input[i]; }

const std::vector<std::size_t>& RasterMosaic::source_inputs(std::size_t s) const {
  return sources_->runs[s]->inputs;
}

const MosaicInputInfo& RasterMosaic::source_info(std::size_t s) const {
  return sources_->runs[s]->info;
}

std::shared_ptr<const RasterSource> RasterMosaic::AcquireSource(std::size_t s) const {
  if (const auto& raster = sources_->rasters[s]) return raster;
  return Acquire(sources_->runs[s]->inputs.front());
}

std::unique_ptr<RasterMosaic> RasterMosaic::Open(const std::vector<MosaicInput>& inputs,
                                                 const MosaicOptions& options) {
  if (inputs.empty()) throw std::invalid_argument("a mosaic needs at least one input");
  std::unique_ptr<RasterMosaic> m(new RasterMosaic());
  m->options_ = options;
  m->options_.max_open = std::max<std::size_t>(1, options.max_open);
  for (const MosaicInput& in : inputs) {
    RasterOpenOptions ro = options.raster;
    ro.cache_bytes = std::size_t(1) << 20;  // the spec only: no pixels are read
    m->AddInput(in, RasterSource::Open(in.path, ro)->spec());
  }
  m->Finish();
  return m;
}

std::unique_ptr<RasterMosaic> RasterMosaic::Of(std::shared_ptr<const RasterSource> source,
                                               const MosaicInput& input,
                                               const MosaicOptions& options) {
  std::unique_ptr<RasterMosaic> m(new RasterMosaic());
  m->options_ = options;
  m->options_.max_open = std::max<std::size_t>(1, options.max_open);
  m->AddInput(input, source->spec());
  // A source placed by RasterOpenOptions::extent: recorded as such, so that
  // a reopening (add) places the file the same way.
  if (source->spec().geo.crs == "RasterOpenOptions::extent" && !m->options_.raster.extent) {
    m->options_.raster.extent = m->infos_.front().extent;
  }
  m->Finish();
  // Open from the start, and never closed: the only input, within max_open.
  m->open_->lru.Insert(0, std::move(source), 1, /*miss=*/false);
  m->open_->peak = 1;
  return m;
}

std::size_t RasterMosaic::finest() const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < infos_.size(); ++i) {
    if (infos_[i].pixel_angle < infos_[best].pixel_angle) best = i;
  }
  return best;
}

int RasterMosaic::vertical_shift(std::size_t i) const {
  return VerticalShiftSign(infos_[i].input.vertical, options_.output_vertical);
}

std::shared_ptr<const RasterSource> RasterMosaic::Acquire(std::size_t i) const {
  OpenInputs& o = *open_;
  int how = 0;
  std::shared_ptr<const RasterSource> source = o.lru.GetOrLoad(i, [&] {
    // Opened once however many threads ask at the same time.
    RasterOpenOptions ro = options_.raster;
    ro.cache_bytes = input_cache_bytes_;
    ro.warn = nullptr;  // warned when the mosaic was opened
    std::unique_ptr<RasterSource> opened = RasterSource::Open(infos_[i].input.path, ro);
    // Its counts join the closed ones when it closes (unless the mosaic
    // has gone by then).
    std::shared_ptr<const RasterSource> shared(
        opened.release(), [state = std::weak_ptr<OpenInputs>(open_), i](const RasterSource* p) {
          if (const auto s = state.lock()) s->Closed(i, p->cache_stats());
          delete p;
        });
    std::lock_guard lock(o.mutex);
    ++o.opens;
    return std::pair{std::move(shared), std::size_t{1}};
  }, &how);
  if (how == 2) {  // opened: the count of open inputs may have grown
    const std::size_t open_now = o.lru.stats().entries;
    std::lock_guard lock(o.mutex);
    o.peak = std::max(o.peak, open_now);
  }
  return source;
}

RasterCacheStats RasterMosaic::cache_stats(std::size_t i) const {
  RasterCacheStats s;
  {
    std::lock_guard lock(open_->mutex);
    s = open_->closed[i];
  }
  if (const auto held = open_->lru.Find(i, /*count=*/false); held && *held) {
    const RasterCacheStats st = (*held)->cache_stats();
    s.block_reads += st.block_reads;
    s.hits += st.hits;
    s.bytes_read += st.bytes_read;
    s.peak_bytes = std::max(s.peak_bytes, st.peak_bytes);
  }
  return s;
}

std::size_t RasterMosaic::opens() const {
  std::lock_guard lock(open_->mutex);
  return open_->opens;
}

std::size_t RasterMosaic::peak_open() const {
  std::lock_guard lock(open_->mutex);
  return open_->peak;
}

// ---------------------------------------------------------------------------
// The tile index.

MosaicTileIndex::MosaicTileIndex(const RasterMosaic& mosaic, const Body& body,
                                 const Mapping& mapping, int level)
    : mosaic_(mosaic), level_(level) {
  const std::size_t n = mosaic.size();
  tiles_.resize(n);
  all_.resize(level + 1);
  bool any_global = false;
  for (std::size_t i = 0; i < n; ++i) {
    const MosaicInputInfo& info = mosaic.info(i);
    if (info.global) any_global = true;
    tiles_[i] = PyramidTiles(body, mapping, info.extent, info.global, level);
  }
  for (std::size_t r = 0; r < n; ++r) {
    const std::size_t i = mosaic.by_priority()[r];
    if (mosaic.info(i).global) {
      global_.push_back(i);
    } else {
      for (const TileKey& t : tiles_[i][level]) regional_[t.id()].push_back(i);
    }
  }
  for (int l = 0; l <= level; ++l) {
    if (any_global) {
      for (std::size_t i = 0; i < n; ++i) {
        if (mosaic.info(i).global) {
          all_[l] = tiles_[i][l];
          break;
        }
      }
      continue;
    }
    std::vector<TileKey>& out = all_[l];
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<TileKey> merged;
      merged.reserve(out.size() + tiles_[i][l].size());
      std::set_union(out.begin(), out.end(), tiles_[i][l].begin(), tiles_[i][l].end(),
                     std::back_inserter(merged));
      out.swap(merged);
    }
  }
}

std::vector<std::size_t> MosaicTileIndex::InputsOf(const TileKey& tile) const {
  const auto it = regional_.find(tile.id());
  if (it == regional_.end()) return global_;
  if (global_.empty()) return it->second;
  std::vector<std::size_t> out;
  out.reserve(global_.size() + it->second.size());
  std::merge(global_.begin(), global_.end(), it->second.begin(), it->second.end(),
             std::back_inserter(out),
             [&](std::size_t a, std::size_t b) { return mosaic_.rank(a) < mosaic_.rank(b); });
  return out;
}

// ---------------------------------------------------------------------------
// Resampling.

namespace {

// Pixels [i0, i1) x [j0, j1) of a grid.
struct GridRect {
  int i0, i1, j0, j1;
};

// The pixels of `grid` that a source's extent (`info`) can reach: the geodetic
// positions of every 8th pixel centre (and the last) are tested against the
// extent grown by the largest step between neighbouring test points (so no
// pixel between test points is missed) and an input pixel (its filter's
// reach); the rectangle of the test points inside, grown by 8 pixels. The
// whole grid for a global input; empty when no test point is inside.
GridRect SourceRect(const MosaicInputInfo& info, const Body& body, const Mapping& mapping,
                    const FaceGrid& grid) {
  const GridRect all{0, grid.width, 0, grid.height};
  if (info.global) return all;
  constexpr int kStride = 8;
  auto points = [](int n) {
    std::vector<int> p;
    for (int k = 0; k < n - 1; k += kStride) p.push_back(k);
    p.push_back(n - 1);
    return p;
  };
  const std::vector<int> xs = points(grid.width), ys = points(grid.height);
  std::vector<LatLon> ll(xs.size() * ys.size());
  for (std::size_t b = 0; b < ys.size(); ++b) {
    for (std::size_t a = 0; a < xs.size(); ++a) {
      const double s = grid.s0 + (xs[a] + 0.5) * grid.step;
      const double t = grid.t0 + (ys[b] + 0.5) * grid.step;
      ll[b * xs.size() + a] = FaceUVToLatLon(body, mapping, UnfoldAdjusted(grid.face, SToU(s), TToV(t)));
    }
  }
  auto lon_step = [](double a, double b) { return std::fabs(std::remainder(a - b, 360.0)); };
  double dlat = 0, dlon = 0;
  for (std::size_t b = 0; b < ys.size(); ++b) {
    for (std::size_t a = 0; a < xs.size(); ++a) {
      const LatLon& p = ll[b * xs.size() + a];
      if (a + 1 < xs.size()) {
        const LatLon& q = ll[b * xs.size() + a + 1];
        dlat = std::max(dlat, std::fabs(p.lat - q.lat));
        dlon = std::max(dlon, lon_step(p.lon, q.lon));
      }
      if (b + 1 < ys.size()) {
        const LatLon& q = ll[(b + 1) * xs.size() + a];
        dlat = std::max(dlat, std::fabs(p.lat - q.lat));
        dlon = std::max(dlon, lon_step(p.lon, q.lon));
      }
    }
  }
  const Extent& e = info.extent;
  const double mlat = dlat + info.spec.geo.lat_step, mlon = dlon + info.spec.geo.lon_step;
  const double span = e.east - e.west;
  int i0 = grid.width, i1 = 0, j0 = grid.height, j1 = 0;
  for (std::size_t b = 0; b < ys.size(); ++b) {
    for (std::size_t a = 0; a < xs.size(); ++a) {
      const LatLon& p = ll[b * xs.size() + a];
      if (p.lat < e.south - mlat || p.lat > e.north + mlat) continue;
      // Longitude east of the extent's west edge, in [span/2 - 180, span/2 + 180).
      const double d = std::remainder(p.lon - e.west - span / 2, 360.0) + span / 2;
      if (span + 2 * mlon < 360 && (d < -mlon || d > span + mlon)) continue;
      i0 = std::min(i0, xs[a]);
      i1 = std::max(i1, xs[a] + 1);
      j0 = std::min(j0, ys[b]);
      j1 = std::max(j1, ys[b] + 1);
    }
  }
  if (i0 >= i1) return GridRect{0, 0, 0, 0};
  return GridRect{std::max(0, i0 - kStride), std::min(grid.width, i1 + kStride),
                   std::max(0, j0 - kStride), std::min(grid.height, j1 + kStride)};
}

}  // namespace

void ResampleMosaic(const RasterMosaic& mosaic, std::span<const std::size_t> inputs,
                    const Body& body, const Mapping& mapping, const FaceGrid& grid,
                    const ResampleOptions& options, float* out, std::span<const PixelRect> rects) {
  const int channels = mosaic.channels();
  const std::size_t pixels = static_cast<std::size_t>(grid.width) * grid.height;
  // The pixels wanted: `rects`, or all.
  const PixelRect whole{0, 0, grid.width, grid.height};
  const std::span<const PixelRect> wanted = rects.empty() ? std::span<const PixelRect>(&whole, 1) : rects;
  auto for_wanted = [&](auto&& f) {
    for (const PixelRect& r : wanted) {
      for (int j = std::max(0, r.y0); j < std::min(grid.height, r.y1); ++j) {
        for (int i = std::max(0, r.x0); i < std::min(grid.width, r.x1); ++i) f(i, j);
      }
    }
  };
  // The sources of `inputs`, in their order (a run's inputs are
  // consecutive in priority: it comes where its first listed one does).
  std::vector<std::size_t> sources;
  for (const std::size_t i : inputs) {
    const std::size_t s = mosaic.source_of(i);
    if (std::find(sources.begin(), sources.end(), s) == sources.end()) sources.push_back(s);
  }
  if (sources.empty()) {
    for_wanted([&](int i, int j) {
      std::fill_n(out + (static_cast<std::size_t>(j) * grid.width + i) * channels, channels, kNaN);
    });
    return;
  }
  // Per-thread scratch, reused (first touches of fresh memory are slow).
  thread_local std::vector<float> values, covered, coverage, undulation;
  // Converts the values of `input` at pixels `part` of the grid to the
  // output datum.
  auto shift = [&](std::size_t source, std::span<const PixelRect> part, float* v) {
    const int sign = mosaic.vertical_shift(mosaic.source_inputs(source).front());
    if (sign == 0) return;
    ResampleOptions go = options;
    go.filter = ResampleFilter::kBilinear;
    undulation.resize(pixels);
    ResamplePixels(mosaic.geoid()->source(), body, mapping, grid, go, part, undulation.data());
    for (const PixelRect& r : part) {
      for (int j = r.y0; j < r.y1; ++j) {
        for (int i = r.x0; i < r.x1; ++i) {
          const std::size_t p = static_cast<std::size_t>(j) * grid.width + i;
          v[p] += static_cast<float>(sign) * undulation[p];
        }
      }
    }
  };
  if (sources.size() == 1) {
    const std::shared_ptr<const RasterSource> source = mosaic.AcquireSource(sources[0]);
    if (rects.empty()) {
      Resample(*source, body, mapping, grid, options, out);
    } else {
      ResamplePixels(*source, body, mapping, grid, options, rects, out);
    }
    shift(sources[0], wanted, out);
    return;
  }
  // Each source in turn fills what those before leave uncovered: a pixel
  // covered c so far takes min(its coverage, 1 - c) of the next source's
  // value (exact for sources that abut, whose footprints' valid samples do
  // not overlap, and for sources that overlap wholly, where the first
  // wins). Each source's values are those of the whole grid
  // (ResamplePixels), at the pixels wanted, still uncovered and within its
  // extent's reach (SourceRect) only: a pixel's value does not depend on
  // which others are computed.
  constexpr float kFull = 1 - 1e-6f;
  for_wanted([&](int i, int j) {
    std::fill_n(out + (static_cast<std::size_t>(j) * grid.width + i) * channels, channels, kNaN);
  });
  covered.assign(pixels, 0.0f);
  values.resize(pixels * channels);
  coverage.resize(pixels);
  std::vector<PixelRect> part;
  for (const std::size_t s : sources) {
    const GridRect reach = SourceRect(mosaic.source_info(s), body, mapping, grid);
    part.clear();
    for (const PixelRect& r : wanted) {
      // The rectangle of this one's pixels still uncovered, within reach.
      int x0 = grid.width, x1 = 0, y0 = grid.height, y1 = 0;
      for (int j = std::max({0, r.y0, reach.j0}); j < std::min({grid.height, r.y1, reach.j1}); ++j) {
        const float* row = covered.data() + static_cast<std::size_t>(j) * grid.width;
        for (int i = std::max({0, r.x0, reach.i0}); i < std::min({grid.width, r.x1, reach.i1}); ++i) {
          if (row[i] >= kFull) continue;
          x0 = std::min(x0, i);
          x1 = std::max(x1, i + 1);
          y0 = std::min(y0, j);
          y1 = j + 1;
        }
      }
      if (x0 < x1) part.push_back({x0, y0, x1, y1});
    }
    if (part.empty()) continue;
    const std::shared_ptr<const RasterSource> source = mosaic.AcquireSource(s);
    ResampleCoverage(*source, body, mapping, grid, options, values.data(), coverage.data(), part);
    shift(s, part, values.data());
    for (const PixelRect& r : part) {
      for (int j = r.y0; j < r.y1; ++j) {
        for (int i = r.x0; i < r.x1; ++i) {
          const std::size_t p = static_cast<std::size_t>(j) * grid.width + i;
          const float have = covered[p];
          if (have >= kFull) continue;
          const float take = std::min(coverage[p], 1 - have);
          if (!(take > 0)) continue;
          float* o = out + p * channels;
          const float* v = values.data() + p * channels;
          if (have > 0) {
            for (int c = 0; c < channels; ++c) o[c] = (o[c] * have + v[c] * take) / (have + take);
          } else {
            std::copy(v, v + channels, o);
          }
          covered[p] = have + take;
        }
      }
    }
  }
}

}  // namespace planet
