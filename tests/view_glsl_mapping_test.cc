// planet-view's GLSL mappings (samples/planet-view/shaders/mapping.glsl)
// against the library's C++ ones, for every method, on a grid over the face:
// the shaders must place vertices where the library puts tiles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gl_context.h"
#include "planet/mapping.h"
#include "renderer.h"
#include "shader_sources.h"

namespace planet::view {
namespace {

// Evaluates AdjustForward and AdjustInverse of mapping.glsl at `points` in a
// compute shader: (forward u', v', inverse u, v) per point.
std::vector<float> RunGlsl(const Mapping& mapping, const std::vector<float>& points) {
  static const char* kMain = R"glsl(
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Points { vec2 points[]; };
layout(std430, binding = 1) writeonly buffer Results { vec4 results[]; };
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= uint(points.length())) return;
  results[i] = vec4(AdjustForward(points[i]), AdjustInverse(points[i]));
}
)glsl";
  const std::string prelude = ShaderPrelude(mapping);
  const GLuint program = CompileProgram(
      {{GL_COMPUTE_SHADER, {prelude.c_str(), shaders::kMapping, kMain}}}, mapping.ToString());
  glUseProgram(program);
  SetMappingUniform(program, mapping);
  const std::size_t n = points.size() / 2;
  GLuint buffers[2];
  glCreateBuffers(2, buffers);
  glNamedBufferStorage(buffers[0], static_cast<GLsizeiptr>(points.size() * sizeof(float)),
                       points.data(), 0);
  glNamedBufferStorage(buffers[1], static_cast<GLsizeiptr>(n * 4 * sizeof(float)), nullptr,
                       GL_MAP_READ_BIT);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buffers[0]);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, buffers[1]);
  glDispatchCompute(static_cast<GLuint>((n + 63) / 64), 1, 1);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  std::vector<float> results(n * 4);
  glGetNamedBufferSubData(buffers[1], 0, static_cast<GLsizeiptr>(results.size() * sizeof(float)),
                          results.data());
  glDeleteBuffers(2, buffers);
  glDeleteProgram(program);
  return results;
}

class GlslMappingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { context_ = new HeadlessContext(); }
  static void TearDownTestSuite() {
    delete context_;
    context_ = nullptr;
  }
  static HeadlessContext* context_;
};
HeadlessContext* GlslMappingTest::context_ = nullptr;

// Every method with its default parameter, and each parameterised one with a
// second parameter too.
std::vector<Mapping> Mappings() {
  std::vector<Mapping> out;
  for (const MappingMethodInfo& info : AllMappingMethods()) {
    out.emplace_back(info.method);
  }
  out.emplace_back(MappingMethod::kTangent, 1.1823);
  out.emplace_back(MappingMethod::kEveritt, 1.2);
  out.emplace_back(MappingMethod::kAlgebraic, 2.5);
  out.emplace_back(MappingMethod::kLogistic, 4.0);
  out.emplace_back(MappingMethod::kSmoothstep, 0.5);
  out.emplace_back(MappingMethod::kTanh, 2.0);
  return out;
}

TEST_F(GlslMappingTest, MatchesTheLibraryOnAGrid) {
  // 129 x 129 points over [-1, 1]^2, edges, corners and centre included.
  constexpr int kSide = 129;
  std::vector<float> points;
  for (int j = 0; j < kSide; ++j) {
    for (int i = 0; i < kSide; ++i) {
      points.push_back(static_cast<float>(-1 + 2.0 * i / (kSide - 1)));
      points.push_back(static_cast<float>(-1 + 2.0 * j / (kSide - 1)));
    }
  }
  for (const Mapping& mapping : Mappings()) {
    SCOPED_TRACE(mapping.ToString());
    const std::vector<float> glsl = RunGlsl(mapping, points);
    // The library's own float evaluation against its double one: the
    // precision float allows for this method (its condition number
    // included).
    double glsl_error = 0, float_error = 0;
    for (std::size_t k = 0; k < points.size() / 2; ++k) {
      const float u = points[2 * k], v = points[2 * k + 1];
      const UV<double> fd = mapping.Forward(double{u}, double{v});
      const UV<double> id = mapping.Inverse(double{u}, double{v});
      const UV<float> ff = mapping.Forward(u, v);
      const UV<float> inf = mapping.Inverse(u, v);
      const double g[4] = {glsl[4 * k], glsl[4 * k + 1], glsl[4 * k + 2], glsl[4 * k + 3]};
      const double want[4] = {fd.u, fd.v, id.u, id.v};
      const double cpu[4] = {ff.u, ff.v, inf.u, inf.v};
      for (int c = 0; c < 4; ++c) {
        ASSERT_TRUE(std::isfinite(g[c])) << "at (" << u << ", " << v << ")";
        glsl_error = std::max(glsl_error, std::fabs(g[c] - want[c]));
        float_error = std::max(float_error, std::fabs(cpu[c] - want[c]));
      }
    }
    std::printf("%-18s GLSL max error %.2e, C++ float %.2e\n", mapping.ToString().c_str(),
                glsl_error, float_error);
    // Within float precision: a few units in the last place of values near 1.
    EXPECT_LE(glsl_error, std::max(4 * float_error, 1e-6));
  }
}

}  // namespace
}  // namespace planet::view
