#include "renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "shader_sources.h"

namespace planet::view {
namespace {

GLint Uniform(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

void SetVec3(GLuint program, const char* name, const glm::dvec3& v) {
  glUniform3f(Uniform(program, name), static_cast<float>(v.x), static_cast<float>(v.y),
              static_cast<float>(v.z));
}

glm::dvec3 ToGlm(const Vec3& v) { return {v.x, v.y, v.z}; }

// The four edges of a G x G grid as (start x, start y, step x, step y),
// clockwise around the tile seen from outside: the skirts' vertices.
std::array<std::array<int, 4>, 4> kSkirtEdges(int g) {
  return {{{0, 0, 1, 0}, {g, 0, 0, 1}, {g, g, -1, 0}, {0, g, 0, -1}}};
}

// Where grid position g in [0, 1]^2 of drawn tile `tile` lies in the stored
// pixels of `data` (the tile itself or an ancestor) of `layout`:
// (gx x + y, gy z + w), pixel-is-area (coords.h step 8).
glm::vec4 PixelMap(const TileKey& tile, const TileKey& data, const TileLayout& layout) {
  const double n = std::ldexp(1.0, tile.level() - data.level());  // drawn tiles per data tile side
  const double ox = tile.x() - data.x() * n, oy = tile.y() - data.y() * n;
  const double scale = layout.tile_size / n;
  return {static_cast<float>(scale), static_cast<float>(ox * scale + layout.border),
          static_cast<float>(scale), static_cast<float>(oy * scale + layout.border)};
}

}  // namespace

GLuint CompileProgram(const std::vector<ShaderStage>& stages, const std::string& what) {
  const GLuint program = glCreateProgram();
  std::vector<GLuint> shaders;
  for (const ShaderStage& stage : stages) {
    const GLuint shader = glCreateShader(stage.type);
    glShaderSource(shader, static_cast<GLsizei>(stage.sources.size()), stage.sources.data(),
                   nullptr);
    glCompileShader(shader);
    GLint ok = 0;
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      GLint length = 0;
      glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
      std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
      glGetShaderInfoLog(shader, length, nullptr, log.data());
      glDeleteShader(shader);
      for (GLuint s : shaders) glDeleteShader(s);
      glDeleteProgram(program);
      throw std::runtime_error(what + ": shader does not compile:\n" + log);
    }
    glAttachShader(program, shader);
    shaders.push_back(shader);
  }
  glLinkProgram(program);
  for (GLuint s : shaders) glDeleteShader(s);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetProgramInfoLog(program, length, nullptr, log.data());
    glDeleteProgram(program);
    throw std::runtime_error(what + ": program does not link:\n" + log);
  }
  return program;
}

Renderer::Renderer(const Body& body, const Mapping& mapping,
                   const std::optional<PoolSpec>& elevation, const std::optional<PoolSpec>& imagery,
                   const RenderOptions& options)
    : body_(body), mapping_(mapping), options_(options) {
  const char* prelude = "#version 450 core\n";
  program_ = CompileProgram({{GL_VERTEX_SHADER, {prelude, shaders::kTerrainVertex}},
                             {GL_FRAGMENT_SHADER, {prelude, shaders::kTerrainFragment}}},
                            "terrain shaders");
  has_elevation_ = elevation.has_value();
  has_imagery_ = imagery.has_value();
  elevation_ = MakePool(elevation, false);
  imagery_ = MakePool(imagery, true);
  BuildMesh();

  // sRGB colour (blending and filtering in linear light) and float depth.
  glCreateRenderbuffers(1, &colour_);
  glNamedRenderbufferStorage(colour_, GL_SRGB8_ALPHA8, options.width, options.height);
  glCreateRenderbuffers(1, &depth_);
  glNamedRenderbufferStorage(depth_, GL_DEPTH_COMPONENT32F, options.width, options.height);
  glCreateFramebuffers(1, &framebuffer_);
  glNamedFramebufferRenderbuffer(framebuffer_, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_);
  glNamedFramebufferRenderbuffer(framebuffer_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
  if (glCheckNamedFramebufferStatus(framebuffer_, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("the offscreen framebuffer (" + std::to_string(options.width) + " x " +
                             std::to_string(options.height) + ") is not complete");
  }
  // Reversed depth: 1 at the near plane, 0 at infinity, in a float buffer.
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);

  GLint extensions = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &extensions);
  for (GLint i = 0; i < extensions; ++i) {
    const char* name = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    statistics_ = statistics_ || std::string(name) == "GL_ARB_pipeline_statistics_query";
  }
  glGenQueries(3, queries_);

  glUseProgram(program_);
  glUniform1i(Uniform(program_, "u_elevation"), 0);
  glUniform1i(Uniform(program_, "u_imagery"), 1);
  glUniform1f(Uniform(program_, "u_exaggeration"), static_cast<float>(options.exaggeration));
  glUniform1i(Uniform(program_, "u_elevation_size"), elevation_.size);
  glUniform1i(Uniform(program_, "u_imagery_size"), imagery_.size);
  glUniform1i(Uniform(program_, "u_lighting"), options.lighting ? 1 : 0);
  glUniform1f(Uniform(program_, "u_ambient"), static_cast<float>(options.ambient));
}

Renderer::~Renderer() {
  glDeleteQueries(3, queries_);
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteRenderbuffers(1, &colour_);
  glDeleteRenderbuffers(1, &depth_);
  glDeleteTextures(1, &elevation_.texture);
  glDeleteTextures(1, &imagery_.texture);
  glDeleteBuffers(1, &vertex_buffer_);
  glDeleteBuffers(1, &index_buffer_);
  for (const auto& [id, mesh] : meshes_) glDeleteBuffers(1, &mesh.buffer);
  glDeleteVertexArrays(1, &vertex_array_);
  glDeleteProgram(program_);
}

Renderer::Pool Renderer::MakePool(const std::optional<PoolSpec>& spec, bool imagery) {
  Pool pool;
  // Without a pyramid the pool is one texel, so that the sampler is complete.
  int layers = 1;
  GLenum format = imagery ? GL_RGBA8 : GL_R32F;
  if (spec) {
    pool.layout = spec->format.layout;
    pool.size = spec->format.stored_size();
    layers = spec->layers;
    if (imagery && spec->srgb) format = GL_SRGB8_ALPHA8;
  }
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &pool.texture);
  glTextureStorage3D(pool.texture, 1, format, pool.size, pool.size, layers);
  glTextureParameteri(pool.texture, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(pool.texture, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(pool.texture, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(pool.texture, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return pool;
}

void Renderer::BuildMesh() {
  // (G + 1)^2 surface vertices (gx, gy, 0), then the skirt: each edge's
  // G + 1 vertices again with z = 1.
  const int g = options_.grid;
  std::vector<float> vertices;
  auto vertex = [&](int i, int j, float skirt) {
    vertices.push_back(static_cast<float>(i) / g);
    vertices.push_back(static_cast<float>(j) / g);
    vertices.push_back(skirt);
  };
  for (int j = 0; j <= g; ++j) {
    for (int i = 0; i <= g; ++i) vertex(i, j, 0);
  }
  auto surface = [g](int i, int j) { return static_cast<GLuint>(j * (g + 1) + i); };
  std::vector<GLuint> indices;
  // Seen from outside the planet, grid x runs right and y down (v' up):
  // these triangles wind counter-clockwise.
  for (int j = 0; j < g; ++j) {
    for (int i = 0; i < g; ++i) {
      const GLuint a = surface(i, j), b = surface(i + 1, j), c = surface(i, j + 1),
                   d = surface(i + 1, j + 1);
      indices.insert(indices.end(), {a, c, b, b, c, d});
    }
  }
  surface_indices_ = static_cast<GLsizei>(indices.size());
  // The four edges as (start, step) in grid coordinates, clockwise around
  // the tile seen from outside; each skirt quad winds so that it faces away
  // from the tile.
  for (const auto& e : kSkirtEdges(g)) {
    const GLuint first = static_cast<GLuint>(vertices.size() / 3);
    for (int k = 0; k <= g; ++k) vertex(e[0] + k * e[2], e[1] + k * e[3], 1);
    for (int k = 0; k < g; ++k) {
      const GLuint top0 = surface(e[0] + k * e[2], e[1] + k * e[3]);
      const GLuint top1 = surface(e[0] + (k + 1) * e[2], e[1] + (k + 1) * e[3]);
      const GLuint low0 = first + static_cast<GLuint>(k), low1 = low0 + 1;
      indices.insert(indices.end(), {top0, top1, low0, top1, low1, low0});
    }
  }
  skirt_indices_ = static_cast<GLsizei>(indices.size()) - surface_indices_;
  vertices_per_tile_ = static_cast<int>(vertices.size() / 3);

  glCreateVertexArrays(1, &vertex_array_);
  glCreateBuffers(1, &vertex_buffer_);
  glNamedBufferStorage(vertex_buffer_, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)),
                       vertices.data(), 0);
  glCreateBuffers(1, &index_buffer_);
  glNamedBufferStorage(index_buffer_, static_cast<GLsizeiptr>(indices.size() * sizeof(GLuint)),
                       indices.data(), 0);
  glVertexArrayVertexBuffer(vertex_array_, 0, vertex_buffer_, 0, 3 * sizeof(float));
  glVertexArrayElementBuffer(vertex_array_, index_buffer_);
  glEnableVertexArrayAttrib(vertex_array_, 0);
  glVertexArrayAttribFormat(vertex_array_, 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(vertex_array_, 0, 0);
  // Each tile's surface points and normals (TileMesh), bound per draw.
  for (GLuint attribute : {1u, 2u}) {
    glEnableVertexArrayAttrib(vertex_array_, attribute);
    glVertexArrayAttribFormat(vertex_array_, attribute, 3, GL_FLOAT, GL_FALSE,
                              (attribute - 1) * 3 * sizeof(float));
    glVertexArrayAttribBinding(vertex_array_, attribute, 1);
  }
}

const Renderer::TileMesh& Renderer::Mesh(const TileKey& key) {
  auto it = meshes_.find(key.id());
  if (it != meshes_.end()) {
    it->second.used = frame_;
    return it->second;
  }
  // The grid's corners on the body, by the library (heights are the
  // shader's: they come from the elevation tile in use).
  const int g = options_.grid;
  TileGridOptions o;
  o.lattice = TileLattice::kPixelCorners;
  TileSurfaceGrid(body_, mapping_, key, TileLayout{g, 0}, o, grid_);
  TileMesh mesh;
  mesh.used = frame_;
  const Vec3& c = grid_.positions[static_cast<std::size_t>(g / 2) * (g + 1) + g / 2];
  mesh.centre = ToGlm(c);
  std::vector<float> data;
  data.reserve(static_cast<std::size_t>(vertices_per_tile_) * 6);
  auto vertex = [&](int i, int j) {
    const std::size_t k = static_cast<std::size_t>(j) * (g + 1) + i;
    const Vec3& p = grid_.positions[k];
    const Vec3& n = grid_.normals[k];
    data.insert(data.end(), {static_cast<float>(p.x - c.x), static_cast<float>(p.y - c.y),
                             static_cast<float>(p.z - c.z), static_cast<float>(n.x),
                             static_cast<float>(n.y), static_cast<float>(n.z)});
  };
  // In BuildMesh's order: the (G + 1)^2 surface vertices, then each edge's.
  for (int j = 0; j <= g; ++j) {
    for (int i = 0; i <= g; ++i) vertex(i, j);
  }
  for (const auto& e : kSkirtEdges(g)) {
    for (int k = 0; k <= g; ++k) vertex(e[0] + k * e[2], e[1] + k * e[3]);
  }
  glCreateBuffers(1, &mesh.buffer);
  glNamedBufferStorage(mesh.buffer, static_cast<GLsizeiptr>(data.size() * sizeof(float)),
                       data.data(), 0);
  return meshes_.emplace(key.id(), mesh).first->second;
}

void Renderer::DropOldMeshes(std::size_t keep) {
  if (meshes_.size() <= keep) return;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> by_use;  // (last frame, id)
  for (const auto& [id, m] : meshes_) by_use.emplace_back(m.used, id);
  std::sort(by_use.begin(), by_use.end());
  for (std::size_t k = 0; k + keep < by_use.size() && by_use[k].first < frame_; ++k) {
    auto it = meshes_.find(by_use[k].second);
    glDeleteBuffers(1, &it->second.buffer);
    meshes_.erase(it);
  }
}

std::size_t Renderer::TrianglesPerTile(bool skirts) const {
  return static_cast<std::size_t>(surface_indices_ + (skirts ? skirt_indices_ : 0)) / 3;
}

void Renderer::UploadElevation(int layer, std::span<const float> values) {
  glTextureSubImage3D(elevation_.texture, 0, 0, 0, layer, elevation_.size, elevation_.size, 1,
                      GL_RED, GL_FLOAT, values.data());
}

void Renderer::UploadImagery(int layer, std::span<const std::uint8_t> rgba) {
  glTextureSubImage3D(imagery_.texture, 0, 0, 0, layer, imagery_.size, imagery_.size, 1, GL_RGBA,
                      GL_UNSIGNED_BYTE, rgba.data());
}

void Renderer::Draw(const Camera& camera, const std::vector<TileDraw>& draws) {
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glViewport(0, 0, options_.width, options_.height);
  // The background's codes go in unconverted; the terrain's linear colours
  // are encoded as they are written.
  glDisable(GL_FRAMEBUFFER_SRGB);
  glClearColor(options_.background[0] / 255.0f, options_.background[1] / 255.0f,
               options_.background[2] / 255.0f, 1.0f);
  glClearDepth(0.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_FRAMEBUFFER_SRGB);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
  // Surfaces face outwards, skirts away from their tile: a crack would show
  // the background, never the inside of the planet.
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);

  glUseProgram(program_);
  const glm::dvec3 eye = camera.eye();
  const glm::mat4 view_projection(camera.ViewProjection());
  glUniformMatrix4fv(Uniform(program_, "u_view_projection"), 1, GL_FALSE, &view_projection[0][0]);
  SetVec3(program_, "u_sun", options_.sun ? *options_.sun
                                          : glm::normalize(-camera.forward() + 0.6 * camera.up() -
                                                           0.4 * camera.right()));
  glBindTextureUnit(0, elevation_.texture);
  glBindTextureUnit(1, imagery_.texture);
  glBindVertexArray(vertex_array_);
  if (statistics_) {
    glBeginQuery(GL_VERTEX_SHADER_INVOCATIONS_ARB, queries_[0]);
    glBeginQuery(GL_FRAGMENT_SHADER_INVOCATIONS_ARB, queries_[1]);
  }
  glBeginQuery(GL_TIME_ELAPSED, queries_[2]);

  ++frame_;
  DropOldMeshes(kKeptMeshes);
  const GLint centre = Uniform(program_, "u_centre");
  const GLint skirt = Uniform(program_, "u_skirt");
  const GLint elevation_layer = Uniform(program_, "u_elevation_layer");
  const GLint elevation_pixels = Uniform(program_, "u_elevation_pixels");
  const GLint imagery_layer = Uniform(program_, "u_imagery_layer");
  const GLint imagery_pixels = Uniform(program_, "u_imagery_pixels");
  auto set_tile = [&](const TileDraw& draw) {
    const TileMesh& mesh = Mesh(draw.key);
    glVertexArrayVertexBuffer(vertex_array_, 1, mesh.buffer, 0, 6 * sizeof(float));
    const glm::vec3 offset(mesh.centre - eye);  // in double, then to float
    glUniform3fv(centre, 1, &offset[0]);
    glUniform1f(skirt, static_cast<float>(draw.skirt));
    const bool elevation = draw.elevation.present && has_elevation_;
    glUniform1i(elevation_layer, elevation ? draw.elevation.layer : -1);
    if (elevation) {
      const glm::vec4 m = PixelMap(draw.key, draw.elevation.key, elevation_.layout);
      glUniform4fv(elevation_pixels, 1, &m[0]);
    }
    const bool imagery = draw.imagery.present && has_imagery_;
    glUniform1i(imagery_layer, imagery ? draw.imagery.layer : -1);
    if (imagery) {
      const glm::vec4 m = PixelMap(draw.key, draw.imagery.key, imagery_.layout);
      glUniform4fv(imagery_pixels, 1, &m[0]);
    }
  };
  // Surfaces front to back, then the skirts: by then the surfaces around a
  // skirt are in the depth buffer, so it is hidden before it is shaded
  // except where it fills a crack.
  for (const TileDraw& draw : draws) {
    set_tile(draw);
    glDrawElements(GL_TRIANGLES, surface_indices_, GL_UNSIGNED_INT, nullptr);
  }
  const void* skirt_start =
      reinterpret_cast<const void*>(static_cast<std::uintptr_t>(surface_indices_) * sizeof(GLuint));
  for (const TileDraw& draw : draws) {
    if (draw.skirt <= 0) continue;
    set_tile(draw);
    glDrawElements(GL_TRIANGLES, skirt_indices_, GL_UNSIGNED_INT, skirt_start);
  }
  glEndQuery(GL_TIME_ELAPSED);
  if (statistics_) {
    glEndQuery(GL_VERTEX_SHADER_INVOCATIONS_ARB);
    glEndQuery(GL_FRAGMENT_SHADER_INVOCATIONS_ARB);
  }
  glBindVertexArray(0);
  drawn_ = true;
}

DrawCounts Renderer::Finish() {
  glFinish();
  DrawCounts counts;
  if (!drawn_) return counts;
  GLuint64 value = 0;
  if (statistics_) {
    glGetQueryObjectui64v(queries_[0], GL_QUERY_RESULT, &value);
    counts.vertices = value;
    glGetQueryObjectui64v(queries_[1], GL_QUERY_RESULT, &value);
    counts.fragments = value;
  }
  glGetQueryObjectui64v(queries_[2], GL_QUERY_RESULT, &value);
  counts.gpu_seconds = 1e-9 * static_cast<double>(value);
  return counts;
}

std::vector<std::uint8_t> Renderer::ReadPixels() {
  std::vector<std::uint8_t> rows(static_cast<std::size_t>(options_.width) * options_.height * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glDisable(GL_FRAMEBUFFER_SRGB);  // the stored sRGB codes, unconverted
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, options_.width, options_.height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  // OpenGL's rows run bottom to top.
  std::vector<std::uint8_t> image(rows.size());
  const std::size_t stride = static_cast<std::size_t>(options_.width) * 4;
  for (int y = 0; y < options_.height; ++y) {
    std::copy_n(rows.data() + (options_.height - 1 - y) * stride, stride, image.data() + y * stride);
  }
  return image;
}

void Renderer::BlitTo(GLuint framebuffer, int width, int height) {
  glDisable(GL_FRAMEBUFFER_SRGB);  // copy the codes as they are
  glBlitNamedFramebuffer(framebuffer_, framebuffer, 0, 0, options_.width, options_.height, 0, 0,
                         width, height, GL_COLOR_BUFFER_BIT, GL_LINEAR);
}

}  // namespace planet::view
