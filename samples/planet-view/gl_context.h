// planet-view: an OpenGL 4.5 core context without a display, through EGL.
//
// The context has no default framebuffer: the renderer draws into its own
// framebuffer object. EGL's surfaceless platform (Mesa: llvmpipe on the CPU,
// or a GPU's Mesa driver) is tried first, then the device platform
// (EGL_EXT_platform_device, which GPU drivers such as NVIDIA's offer).
#pragma once

#include <string>

namespace planet::view {

/// A headless OpenGL 4.5 core context, current on the creating thread for
/// its whole life.
class HeadlessContext {
 public:
  /// Creates the context and makes it current. Throws std::runtime_error
  /// saying what failed (no EGL display, no OpenGL 4.5 core context).
  HeadlessContext();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;

  /// Which EGL platform gave the display: "surfaceless" or "device".
  const std::string& platform() const { return platform_; }

 private:
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  std::string platform_;
};

/// GL_RENDERER and GL_VERSION of the current context, e.g. "llvmpipe (LLVM
/// 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6".
std::string DescribeCurrentContext();

}  // namespace planet::view
