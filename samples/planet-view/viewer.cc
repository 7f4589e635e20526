#include "viewer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "planet/raster.h"
#include "tile_upload.h"

namespace planet::view {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

const PyramidManifest& ManifestOf(const TileSource& source) {
  return source.current()->manifest();
}

std::size_t LayerBytes(const PyramidStream& stream) {
  const TileFormat& f = stream.streamer->generation()->manifest().format;
  return static_cast<std::size_t>(f.stored_size()) * f.stored_size() * 4;  // R32F or RGBA8
}

}  // namespace

Viewer::Viewer(std::shared_ptr<TileSource> elevation, std::shared_ptr<TileSource> imagery,
               const ViewerOptions& options)
    : options_(options) {
  if (!elevation && !imagery) throw std::invalid_argument("planet-view needs a pyramid to show");
  // The generations opened now fix the kind, body and mapping: a later one
  // that changes them is refused (StartGeneration).
  if (elevation && ManifestOf(*elevation).kind != "elevation") {
    throw std::invalid_argument(elevation->name() + " holds " + ManifestOf(*elevation).kind +
                                ", not elevation");
  }
  if (imagery && ManifestOf(*imagery).kind != "imagery") {
    throw std::invalid_argument(imagery->name() + " holds " + ManifestOf(*imagery).kind +
                                ", not imagery");
  }
  const TileSource& first = elevation ? *elevation : *imagery;
  body_ = ManifestOf(first).GetBody();
  mapping_ = ManifestOf(first).GetMapping();
  if (elevation && imagery) {
    const PyramidManifest& e = ManifestOf(*elevation);
    const PyramidManifest& i = ManifestOf(*imagery);
    if (i.GetBody() != body_ || i.GetMapping() != mapping_) {
      throw std::invalid_argument(
          "the two pyramids must share body and mapping: " + elevation->name() + " is " + e.body +
          ", " + mapping_.ToString() + "; " + imagery->name() + " is " + i.body + ", " +
          i.GetMapping().ToString());
    }
  }
  elevation_.source = std::move(elevation);
  imagery_.source = std::move(imagery);
  TileStreamerOptions so;
  so.threads = options.loader_threads;
  so.byte_budget = options.cpu_cache_bytes;
  so.refresh_interval_s = options.refresh_interval_s;
  for (PyramidStream* s : {&elevation_, &imagery_}) {
    if (!s->source) continue;
    s->streamer = std::make_unique<TileStreamer>(s->source, so);
    s->stored_size = s->streamer->generation()->manifest().format.stored_size();
  }

  // Both pools get the same number of layers: a drawn tile needs one of each.
  std::size_t per_tile = 0;
  for (const PyramidStream* s : {&elevation_, &imagery_}) {
    if (s->source) per_tile += LayerBytes(*s);
  }
  GLint max_layers = 0;
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  const int layers = static_cast<int>(
      std::clamp<std::size_t>(options.gpu_budget / per_tile, 64, static_cast<std::size_t>(max_layers)));
  std::optional<PoolSpec> elevation_pool, imagery_pool;
  if (elevation_.source) {
    elevation_pool = PoolSpec{ManifestOf(*elevation_.source).format, false, layers};
  }
  if (imagery_.source) {
    imagery_pool = PoolSpec{ManifestOf(*imagery_.source).format, ManifestOf(*imagery_.source).srgb,
                            layers};
  }
  layers_ = layers;
  RenderOptions render = options.render;
  render.grid = options.terrain.grid;
  render.exaggeration = options.terrain.exaggeration;
  options_.render = render;
  renderer_ = std::make_unique<Renderer>(body_, mapping_, elevation_pool, imagery_pool, render);

  double lowest = 0;
  if (elevation_.source && std::isfinite(ManifestOf(*elevation_.source).value_min)) {
    lowest = ManifestOf(*elevation_.source).value_min;
  }
  terrain_ = std::make_unique<Terrain>(body_, mapping_, lowest, options.terrain);

  for (PyramidStream* s : {&elevation_, &imagery_}) {
    if (s->source) StartGeneration(*s);
  }
}

void Viewer::StartGeneration(PyramidStream& stream) {
  const std::shared_ptr<const PyramidGeneration> g = stream.streamer->generation();
  const PyramidManifest& m = g->manifest();
  if (m.GetBody() != body_ || m.GetMapping() != mapping_ ||
      m.kind != (&stream == &imagery_ ? "imagery" : "elevation") ||
      m.format.stored_size() != stream.stored_size) {
    throw InputError(stream.source->name() + ": its new version " + g->version() +
                     " changes the body, mapping, kind or tile size; restart planet-view to "
                     "show it");
  }
  for (auto& [id, r] : stream.requests) r.Cancel();
  stream.requests.clear();
  if (!stream.version.empty()) ++stream.generation_switches;
  stream.version = g->version();
  stream.residency = std::make_unique<TileResidency>(layers_);
  // Level 0 first, in full: the stand-ins of last resort, never evicted.
  std::vector<TileKey> roots;
  for (Face face = 0; face < kFaceCount; ++face) roots.emplace_back(face, 0, 0, 0);
  Want(stream, roots);
  std::size_t done = 0, dropped = 0;
  while (done < roots.size()) {
    WaitForOne(stream);
    done += Upload(stream, &stream == &imagery_, roots.size(), &dropped);
    if (!stream.errors.empty()) throw InputError(stream.errors.front());
  }
}

void Viewer::Want(PyramidStream& stream, const std::vector<TileKey>& wanted) {
  std::unordered_map<std::uint64_t, TileRequest> kept;
  kept.reserve(wanted.size());
  // Most wanted first: priorities count down from the number of tiles.
  double priority = static_cast<double>(wanted.size());
  for (const TileKey& key : wanted) {
    const std::uint64_t id = key.id();
    auto it = stream.requests.find(id);
    if (it != stream.requests.end()) {
      it->second.SetPriority(priority);
      kept.emplace(id, std::move(it->second));
      stream.requests.erase(it);
    } else if (!kept.count(id) && !stream.residency->Find(key) && !stream.residency->IsAbsent(key)) {
      kept.emplace(id, stream.streamer->Request(key, priority));
    }
    priority -= 1;
  }
  // Done requests stay until taken; pending ones no longer wanted go.
  for (auto& [id, r] : stream.requests) {
    if (r.done()) {
      kept.emplace(id, std::move(r));
    } else {
      r.Cancel();
    }
  }
  stream.requests = std::move(kept);
}

void Viewer::WaitForOne(PyramidStream& stream) {
  const TileRequest* pending = nullptr;
  for (const auto& [id, r] : stream.requests) {
    if (r.done()) return;
    if (!pending) pending = &r;
  }
  if (pending) pending->Wait();
}

TerrainLayer Viewer::Layer(const PyramidStream& stream) const {
  if (!stream.source) return {};
  const PyramidManifest& m = stream.streamer->generation()->manifest();
  return {stream.residency.get(), m.max_level, m.format.layout.tile_size};
}

std::size_t Viewer::Upload(PyramidStream& stream, bool imagery, std::size_t max_uploads,
                           std::size_t* dropped) {
  std::size_t taken = 0;
  for (auto it = stream.requests.begin(); it != stream.requests.end() && taken < max_uploads;) {
    const TileRequest& r = it->second;
    if (!r.done()) {
      ++it;
      continue;
    }
    ++taken;
    const TileKey key = r.key();
    const std::shared_ptr<const StreamedTile> tile = r.tile();
    const std::string error = r.error();
    it = stream.requests.erase(it);
    if (!tile) {
      // Failed (cancelled ones are never kept).
      stream.errors.push_back(error);
      stream.residency->MarkAbsent(key);  // not asked for again
      continue;
    }
    if (tile->generation->version() != stream.version) continue;  // a switch is coming
    if (!tile->present) {
      stream.residency->MarkAbsent(key);
      continue;
    }
    const GpuTile gpu = PrepareForGpu(*tile);
    const std::optional<int> layer =
        stream.residency->Insert(key, gpu.range, key.level() == 0, frame_);
    if (!layer) {
      ++*dropped;
      continue;
    }
    if (imagery) {
      renderer_->UploadImagery(*layer, gpu.rgba);
    } else {
      renderer_->UploadElevation(*layer, gpu.elevation);
    }
  }
  return taken;
}

FrameStats Viewer::RenderFrame(const Camera& camera, std::size_t max_uploads) {
  FrameStats stats;
  const auto start = Clock::now();
  // A new generation replaces every tile of its pyramid before drawing.
  for (PyramidStream* s : {&elevation_, &imagery_}) {
    if (s->source && s->streamer->generation()->version() != s->version) StartGeneration(*s);
  }
  if (elevation_.source) stats.uploads += Upload(elevation_, false, max_uploads, &stats.dropped);
  if (imagery_.source) stats.uploads += Upload(imagery_, true, max_uploads, &stats.dropped);
  stats.upload_seconds = SecondsSince(start);

  const auto select_start = Clock::now();
  TerrainSelection selection = terrain_->Select(camera, Layer(elevation_), Layer(imagery_));
  for (const TileDraw& draw : selection.draws) {
    if (draw.elevation.present) elevation_.residency->Touch(draw.elevation.key, frame_);
    if (draw.imagery.present) imagery_.residency->Touch(draw.imagery.key, frame_);
  }
  if (elevation_.source) Want(elevation_, selection.wanted_elevation);
  if (imagery_.source) Want(imagery_, selection.wanted_imagery);
  stats.wanted = selection.wanted_elevation.size() + selection.wanted_imagery.size();
  stats.select_seconds = SecondsSince(select_start);

  const auto draw_start = Clock::now();
  renderer_->Draw(camera, selection.draws);
  stats.gpu = renderer_->Finish();
  stats.draw_seconds = SecondsSince(draw_start);

  stats.terrain = selection.stats;
  stats.triangles = selection.draws.size() * renderer_->TrianglesPerTile(options_.terrain.skirts);
  stats.seconds = SecondsSince(start);
  ++frame_;
  return stats;
}

FrameStats Viewer::RenderComplete(const Camera& camera, int max_frames, int* frames) {
  FrameStats stats;
  int n = 0;
  while (n < max_frames) {
    stats = RenderFrame(camera, std::size_t(-1));
    ++n;
    if (stats.wanted == 0) break;
    // Loaded tiles that found no free layer: the view wants more tiles than
    // the pools hold, and more frames will not change that.
    if (stats.dropped > 0 && n > 1) break;
    for (PyramidStream* s : {&elevation_, &imagery_}) {
      if (s->source) WaitForOne(*s);
    }
  }
  if (frames) *frames = n;
  return stats;
}

}  // namespace planet::view
