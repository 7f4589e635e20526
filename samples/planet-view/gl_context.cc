#include "gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <stdexcept>
#include <vector>

#include "gl.h"

namespace planet::view {
namespace {

// EGL extension entry points are looked up at run time (eglext.h declares
// only their types).
template <typename F>
F EglFunction(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

bool HasExtension(const char* list, const std::string& name) {
  if (!list) return false;
  const std::string all = std::string(" ") + list + " ";
  return all.find(" " + name + " ") != std::string::npos;
}

// An initialised display on `platform`, or EGL_NO_DISPLAY.
EGLDisplay OpenDisplay(EGLenum platform, void* native) {
  auto get_display = EglFunction<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (!get_display) return EGL_NO_DISPLAY;
  EGLDisplay display = get_display(platform, native, nullptr);
  if (display == EGL_NO_DISPLAY) return EGL_NO_DISPLAY;
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) return EGL_NO_DISPLAY;
  return display;
}

// The last EGL error as text, "EGL error 0x3003".
std::string EglError() {
  char text[32];
  std::snprintf(text, sizeof text, "EGL error 0x%x", static_cast<unsigned>(eglGetError()));
  return text;
}

}  // namespace

HeadlessContext::HeadlessContext() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  EGLDisplay display = EGL_NO_DISPLAY;
  if (HasExtension(client, "EGL_MESA_platform_surfaceless")) {
    display = OpenDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY);
    if (display != EGL_NO_DISPLAY) platform_ = "surfaceless";
  }
  if (display == EGL_NO_DISPLAY && HasExtension(client, "EGL_EXT_platform_device")) {
    auto query_devices = EglFunction<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
    EGLint count = 0;
    if (query_devices && query_devices(0, nullptr, &count) && count > 0) {
      std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
      query_devices(count, devices.data(), &count);
      for (EGLDeviceEXT device : devices) {
        display = OpenDisplay(EGL_PLATFORM_DEVICE_EXT, device);
        if (display != EGL_NO_DISPLAY) {
          platform_ = "device";
          break;
        }
      }
    }
  }
  if (display == EGL_NO_DISPLAY) {
    throw std::runtime_error(
        "no EGL display for offscreen rendering (neither EGL_MESA_platform_surfaceless nor "
        "EGL_EXT_platform_device works; is libegl-mesa0 installed?)");
  }
  display_ = display;
  if (!eglBindAPI(EGL_OPENGL_API)) {
    eglTerminate(display);
    throw std::runtime_error("EGL cannot bind the OpenGL API");
  }
  // No surface: the renderer draws into framebuffer objects only.
  const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                               EGL_CONTEXT_OPENGL_PROFILE_MASK,
                               EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext context = eglCreateContext(display, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
  if (context == EGL_NO_CONTEXT) {
    eglTerminate(display);
    throw std::runtime_error("EGL cannot create an OpenGL 4.5 core context (" + EglError() + ")");
  }
  context_ = context;
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
    eglDestroyContext(display, context);
    eglTerminate(display);
    throw std::runtime_error("EGL cannot make the OpenGL context current without a surface");
  }
}

HeadlessContext::~HeadlessContext() {
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display_, context_);
  eglTerminate(display_);
}

std::string DescribeCurrentContext() {
  auto text = [](GLenum name) {
    const GLubyte* s = glGetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return text(GL_RENDERER) + ", OpenGL " + text(GL_VERSION);
}

}  // namespace planet::view
