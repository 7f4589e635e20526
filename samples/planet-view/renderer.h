// planet-view: the OpenGL side: texture pools, the tile mesh, the terrain
// shaders and the offscreen framebuffer.
//
// Each pyramid's resident tiles live in one 2D texture array (a layer per
// tile, the stored (N + 2B)^2 pixels with their borders): float32 elevation
// (linear filtering for the fragment shader, exact texel fetches in the
// vertex shader) and RGBA8 imagery (sRGB-decoding when the pyramid is sRGB,
// so that filtering and lighting happen in linear light). Every tile is
// drawn with one shared grid mesh of G x G quads plus a skirt along each
// edge; the vertex shader places it (terrain.vert). The image is drawn into
// an sRGB colour buffer with a float depth buffer (reversed depth), which
// ReadPixels reads or BlitTo copies to a window.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>

#include "camera.h"
#include "gl.h"
#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/store.h"
#include "planet/tile_geometry.h"
#include "terrain.h"

namespace planet::view {

/// How the renderer draws.
struct RenderOptions {
  int width = 1280, height = 720;  ///< image size, pixels
  int grid = 32;                   ///< quads per tile side
  double exaggeration = 1;         ///< heights are multiplied by this
  bool lighting = true;            ///< false: imagery or ramp colours as they are
  std::array<std::uint8_t, 3> background{0, 0, 0};  ///< sRGB codes, stored as they are
  /// Unit direction towards the light, ECEF; unset: from behind the camera,
  /// above and to the left of it.
  std::optional<glm::dvec3> sun;
  double ambient = 0.12;           ///< light on surfaces facing away from the sun
};

/// A pyramid's texture pool: its tile format and how many tiles it holds.
struct PoolSpec {
  TileFormat format;
  bool srgb = false;  ///< imagery codes are sRGB
  int layers = 1;
};

/// What the GPU did for one Draw, from OpenGL queries (zero where the
/// implementation lacks ARB_pipeline_statistics_query). Unlike times, the
/// counts do not depend on the machine's load.
struct DrawCounts {
  std::uint64_t vertices = 0;   ///< vertex shader invocations
  /// Fragment shader invocations as the implementation counts them
  /// (llvmpipe: before its early depth test, so rejected fragments too).
  std::uint64_t fragments = 0;
  double gpu_seconds = 0;       ///< GL_TIME_ELAPSED of the draws
};

/// Draws tiles with the terrain shaders. Needs a current OpenGL 4.5 core
/// context for its whole life (and is only used on that context's thread).
class Renderer {
 public:
  /// A renderer for `body` and `mapping` with an elevation pool and an
  /// imagery pool (either may be unset). Throws std::runtime_error when the
  /// shaders do not compile or the framebuffer cannot be made.
  Renderer(const Body& body, const Mapping& mapping, const std::optional<PoolSpec>& elevation,
           const std::optional<PoolSpec>& imagery, const RenderOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const RenderOptions& options() const { return options_; }
  /// Triangles of one drawn tile: 2 G^2, plus 8 G for the skirts.
  std::size_t TrianglesPerTile(bool skirts) const;

  /// Uploads an elevation tile (S x S floats) into `layer` of the pool.
  void UploadElevation(int layer, std::span<const float> values);
  /// Uploads an imagery tile (S x S x 4 codes) into `layer` of the pool.
  void UploadImagery(int layer, std::span<const std::uint8_t> rgba);

  /// Draws `draws` (front to back) seen by `camera` into the framebuffer.
  /// Returns at once; Finish waits for the drawing to complete.
  void Draw(const Camera& camera, const std::vector<TileDraw>& draws);
  /// Waits until every command issued so far has completed (glFinish), and
  /// returns the counts of the last Draw.
  DrawCounts Finish();
  /// The image: width x height RGBA8 pixels, sRGB codes, rows top to bottom.
  std::vector<std::uint8_t> ReadPixels();
  /// Copies the image into `framebuffer` (0: a window's), scaled to
  /// width x height.
  void BlitTo(GLuint framebuffer, int width, int height);

 private:
  struct Pool {
    GLuint texture = 0;
    int size = 1;      // stored pixels per side
    TileLayout layout;
  };
  // A tile's surface points (relative to `centre`) and normals, in a GL
  // buffer: the library's TileSurfaceGrid of the grid's corners.
  struct TileMesh {
    GLuint buffer = 0;
    glm::dvec3 centre;      // ECEF metres
    std::uint64_t used = 0;  // the last frame that drew it
  };
  // Meshes kept for tiles not drawn this frame (about 1200 x 24 bytes each).
  static constexpr std::size_t kKeptMeshes = 8192;
  Pool MakePool(const std::optional<PoolSpec>& spec, bool imagery);
  void BuildMesh();
  // The mesh of `key`, made on first use.
  const TileMesh& Mesh(const TileKey& key);
  // Deletes the least recently drawn meshes beyond `keep` (never this
  // frame's).
  void DropOldMeshes(std::size_t keep);

  Body body_;
  Mapping mapping_;
  RenderOptions options_;
  GLuint program_ = 0, vertex_array_ = 0, vertex_buffer_ = 0, index_buffer_ = 0;
  GLuint framebuffer_ = 0, colour_ = 0, depth_ = 0;
  GLsizei surface_indices_ = 0, skirt_indices_ = 0;
  int vertices_per_tile_ = 0;
  std::unordered_map<std::uint64_t, TileMesh> meshes_;
  std::uint64_t frame_ = 0;
  TileGrid grid_;  // reused by Mesh
  Pool elevation_, imagery_;
  bool has_elevation_ = false, has_imagery_ = false;
  bool statistics_ = false;  // ARB_pipeline_statistics_query
  GLuint queries_[3] = {0, 0, 0};  // vertices, fragments, time
  bool drawn_ = false;             // the queries hold a Draw's results
};

/// One stage of a shader program: its type (GL_VERTEX_SHADER, ...) and its
/// source, the strings joined in order.
struct ShaderStage {
  GLenum type;
  std::vector<const char*> sources;
};

/// Compiles and links `stages` into a program. Throws std::runtime_error
/// with the compiler's or linker's log, naming `what`.
GLuint CompileProgram(const std::vector<ShaderStage>& stages, const std::string& what);

}  // namespace planet::view
