// planet-view: one frame from start to end.
//
// A Viewer ties the pieces together: per pyramid a TileSource, a TileLoader
// (background threads) and a TileResidency (the GPU pool's books), plus the
// Terrain selection and the Renderer. A frame (RenderFrame) uploads tiles
// that finished loading (up to a limit, evicting least recently used ones),
// selects the tiles to draw, tells the loaders what it wants next, draws
// and waits for the drawing to finish.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "camera.h"
#include "planet/body.h"
#include "planet/mapping.h"
#include "renderer.h"
#include "terrain.h"
#include "tile_residency.h"
#include "tile_loader.h"
#include "tile_source.h"

namespace planet::view {

/// Everything a Viewer is set up with.
struct ViewerOptions {
  TerrainOptions terrain;      ///< its exaggeration and grid are the renderer's too
  RenderOptions render;
  int loader_threads = 2;      ///< per pyramid
  /// GPU memory for the two texture pools together, bytes: both get the
  /// same number of layers (a drawn tile needs one of each), as many as fit.
  std::size_t gpu_budget = std::size_t(256) << 20;
};

/// What one frame did and cost.
struct FrameStats {
  double seconds = 0;           ///< wall time of the whole frame
  double upload_seconds = 0;    ///< uploading finished tiles
  double select_seconds = 0;    ///< level of detail and culling
  double draw_seconds = 0;      ///< issuing draws and waiting for them
  std::size_t uploads = 0;      ///< tiles uploaded in this frame
  std::size_t dropped = 0;      ///< loaded tiles with no free layer (pool too small)
  std::size_t triangles = 0;    ///< triangles drawn
  DrawCounts gpu;               ///< shader invocations and GPU time of the draws
  std::size_t wanted = 0;       ///< tiles still wanted after the frame
  TerrainStats terrain;
};

/// One pyramid's tile pipeline: source, loader, residency.
struct PyramidStream {
  std::unique_ptr<TileSource> source;
  std::unique_ptr<TileLoader> loader;
  std::unique_ptr<TileResidency> residency;
  std::vector<std::string> errors;  ///< tiles that could not be read or decoded
};

/// Renders frames of an elevation pyramid and/or an imagery pyramid (at least
/// one). Needs a current OpenGL 4.5 core context on the calling thread.
class Viewer {
 public:
  /// Opens the streams, checks that both pyramids share body and mapping
  /// (std::invalid_argument otherwise, naming both) and loads the level-0
  /// tiles (pinned in the pools). Throws InputError when a source fails.
  Viewer(std::unique_ptr<TileSource> elevation, std::unique_ptr<TileSource> imagery,
         const ViewerOptions& options);

  const Body& body() const { return body_; }
  const Mapping& mapping() const { return mapping_; }
  /// The size of the images a Camera for this viewer should have.
  int width() const { return options_.render.width; }
  int height() const { return options_.render.height; }
  Renderer& renderer() { return *renderer_; }
  /// The pyramid streams; null where there is no such pyramid.
  const PyramidStream* elevation() const { return elevation_.source ? &elevation_ : nullptr; }
  const PyramidStream* imagery() const { return imagery_.source ? &imagery_ : nullptr; }

  /// One frame from `camera`, uploading at most `max_uploads` tiles per pyramid.
  FrameStats RenderFrame(const Camera& camera, std::size_t max_uploads);
  /// Frames from `camera` until every tile it wants is resident (or absent),
  /// waiting for the loaders in between, at most `max_frames` of them; the
  /// last frame's stats, with `frames` set to how many were drawn.
  FrameStats RenderComplete(const Camera& camera, int max_frames, int* frames);

 private:
  std::size_t Upload(PyramidStream& stream, bool imagery, std::size_t max_uploads,
                     std::size_t* dropped);
  TerrainLayer Layer(const PyramidStream& stream) const;

  ViewerOptions options_;
  PyramidStream elevation_, imagery_;
  Body body_;
  Mapping mapping_;
  std::unique_ptr<Terrain> terrain_;
  std::unique_ptr<Renderer> renderer_;
  std::uint64_t frame_ = 1;
};

}  // namespace planet::view
