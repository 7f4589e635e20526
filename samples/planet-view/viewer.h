// planet-view: one frame from start to end.
//
// A Viewer ties the pieces together: per pyramid the library's TileStreamer
// (planet/tile_stream.h: background reads from a directory, an archive or
// `planet-tile serve`, one decoded-tile cache, generations) and a
// TileResidency (the GPU pool's books), plus the Terrain selection and the
// Renderer. A frame (RenderFrame) uploads tiles whose requests are done (up
// to a limit, evicting least recently used ones), selects the tiles to draw,
// requests what it wants next (most wanted first, cancelling the rest), draws
// and waits for the drawing to finish. When a streamer moves to a new
// generation of its pyramid, the pool is emptied and refilled from it, so a
// frame never draws tiles of two generations.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "camera.h"
#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/tile_stream.h"
#include "renderer.h"
#include "terrain.h"
#include "tile_residency.h"

namespace planet::view {

/// Everything a Viewer is set up with.
struct ViewerOptions {
  TerrainOptions terrain;      ///< its exaggeration and grid are the renderer's too
  RenderOptions render;
  int loader_threads = 2;      ///< the streamer's threads, per pyramid
  /// The streamer's cache of decoded tiles, per pyramid, bytes.
  std::size_t cpu_cache_bytes = std::size_t(64) << 20;
  /// How often each streamer looks for a new generation of its pyramid
  /// (seconds, > 0); a new one replaces every drawn tile at once.
  double refresh_interval_s = 1;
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

/// One pyramid's tile pipeline: the library's streamer (source, threads,
/// cache, generations), the requests in flight and the GPU pool's books.
struct PyramidStream {
  std::shared_ptr<TileSource> source;
  std::unique_ptr<TileStreamer> streamer;
  /// The generation whose tiles the pool holds (all of them from it).
  std::string version;
  int stored_size = 0;  ///< pixels per side of its tiles (the pool's layers)
  /// Requests not yet taken, by tile id.
  std::unordered_map<std::uint64_t, TileRequest> requests;
  std::unique_ptr<TileResidency> residency;
  std::vector<std::string> errors;  ///< tiles that could not be read or decoded
  std::uint64_t generation_switches = 0;  ///< times the pool was emptied for a new generation
};

/// Renders frames of an elevation pyramid and/or an imagery pyramid (at least
/// one). Needs a current OpenGL 4.5 core context on the calling thread.
class Viewer {
 public:
  /// Opens the streams, checks that both pyramids share body and mapping
  /// (std::invalid_argument otherwise, naming both) and loads the level-0
  /// tiles (pinned in the pools). Throws InputError when a source fails.
  Viewer(std::shared_ptr<TileSource> elevation, std::shared_ptr<TileSource> imagery,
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
  // Asks for `wanted` (most wanted first), cancelling what is no longer wanted.
  void Want(PyramidStream& stream, const std::vector<TileKey>& wanted);
  // Empties the pool for the streamer's generation and loads its level 0.
  void StartGeneration(PyramidStream& stream);
  // Blocks until some request of `stream` is done (none pending: at once).
  static void WaitForOne(PyramidStream& stream);
  int layers_ = 0;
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
