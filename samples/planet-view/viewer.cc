#include "viewer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "planet/raster.h"

namespace planet::view {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::size_t LayerBytes(const PyramidStream& stream) {
  const TileFormat& f = stream.source->manifest().format;
  return static_cast<std::size_t>(f.stored_size()) * f.stored_size() * 4;  // R32F or RGBA8
}

}  // namespace

Viewer::Viewer(std::unique_ptr<TileSource> elevation, std::unique_ptr<TileSource> imagery,
               const ViewerOptions& options)
    : options_(options) {
  if (!elevation && !imagery) throw std::invalid_argument("planet-view needs a pyramid to show");
  if (elevation && elevation->manifest().kind != "elevation") {
    throw std::invalid_argument(elevation->name() + " holds " + elevation->manifest().kind +
                                ", not elevation");
  }
  if (imagery && imagery->manifest().kind != "imagery") {
    throw std::invalid_argument(imagery->name() + " holds " + imagery->manifest().kind +
                                ", not imagery");
  }
  const TileSource& first = elevation ? *elevation : *imagery;
  body_ = first.manifest().GetBody();
  mapping_ = first.manifest().GetMapping();
  if (elevation && imagery) {
    const PyramidManifest& e = elevation->manifest();
    const PyramidManifest& i = imagery->manifest();
    if (i.GetBody() != body_ || i.GetMapping() != mapping_) {
      throw std::invalid_argument(
          "the two pyramids must share body and mapping: " + elevation->name() + " is " + e.body +
          ", " + mapping_.ToString() + "; " + imagery->name() + " is " + i.body + ", " +
          i.GetMapping().ToString());
    }
  }
  elevation_.source = std::move(elevation);
  imagery_.source = std::move(imagery);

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
    elevation_pool = PoolSpec{elevation_.source->manifest().format, false, layers};
  }
  if (imagery_.source) {
    imagery_pool = PoolSpec{imagery_.source->manifest().format, imagery_.source->manifest().srgb,
                            layers};
  }
  RenderOptions render = options.render;
  render.grid = options.terrain.grid;
  render.exaggeration = options.terrain.exaggeration;
  options_.render = render;
  renderer_ = std::make_unique<Renderer>(body_, mapping_, elevation_pool, imagery_pool, render);

  double lowest = 0;
  if (elevation_.source && std::isfinite(elevation_.source->manifest().value_min)) {
    lowest = elevation_.source->manifest().value_min;
  }
  terrain_ = std::make_unique<Terrain>(body_, mapping_, lowest, options.terrain);

  for (PyramidStream* s : {&elevation_, &imagery_}) {
    if (!s->source) continue;
    s->loader = std::make_unique<TileLoader>(*s->source, options.loader_threads);
    s->residency = std::make_unique<TileResidency>(layers);
    // Level 0 first, in full: the stand-ins of last resort, never evicted.
    std::vector<TileKey> roots;
    for (Face face = 0; face < kFaceCount; ++face) roots.emplace_back(face, 0, 0, 0);
    s->loader->SetWanted(roots);
    std::size_t done = 0, dropped = 0;
    while (done < roots.size()) {
      s->loader->WaitForFinished();
      done += Upload(*s, s == &imagery_, roots.size(), &dropped);
      if (!s->errors.empty()) throw InputError(s->errors.front());
    }
  }
}

TerrainLayer Viewer::Layer(const PyramidStream& stream) const {
  if (!stream.source) return {};
  const PyramidManifest& m = stream.source->manifest();
  return {stream.residency.get(), m.max_level, m.format.layout.tile_size};
}

std::size_t Viewer::Upload(PyramidStream& stream, bool imagery, std::size_t max_uploads,
                           std::size_t* dropped) {
  std::size_t taken = 0;
  for (LoadedTile& tile : stream.loader->TakeFinished(max_uploads)) {
    ++taken;
    if (!tile.error.empty()) {
      stream.errors.push_back(tile.error);
      stream.residency->MarkAbsent(tile.key);  // not asked for again
      continue;
    }
    if (!tile.present) {
      stream.residency->MarkAbsent(tile.key);
      continue;
    }
    const std::optional<int> layer =
        stream.residency->Insert(tile.key, tile.range, tile.key.level() == 0, frame_);
    if (!layer) {
      ++*dropped;
      continue;
    }
    if (imagery) {
      renderer_->UploadImagery(*layer, tile.rgba);
    } else {
      renderer_->UploadElevation(*layer, tile.elevation);
    }
  }
  return taken;
}

FrameStats Viewer::RenderFrame(const Camera& camera, std::size_t max_uploads) {
  FrameStats stats;
  const auto start = Clock::now();
  if (elevation_.source) stats.uploads += Upload(elevation_, false, max_uploads, &stats.dropped);
  if (imagery_.source) stats.uploads += Upload(imagery_, true, max_uploads, &stats.dropped);
  stats.upload_seconds = SecondsSince(start);

  const auto select_start = Clock::now();
  TerrainSelection selection = terrain_->Select(camera, Layer(elevation_), Layer(imagery_));
  for (const TileDraw& draw : selection.draws) {
    if (draw.elevation.present) elevation_.residency->Touch(draw.elevation.key, frame_);
    if (draw.imagery.present) imagery_.residency->Touch(draw.imagery.key, frame_);
  }
  if (elevation_.source) elevation_.loader->SetWanted(selection.wanted_elevation);
  if (imagery_.source) imagery_.loader->SetWanted(selection.wanted_imagery);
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
      if (s->source) s->loader->WaitForFinished();
    }
  }
  if (frames) *frames = n;
  return stats;
}

}  // namespace planet::view
