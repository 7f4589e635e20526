// planet-view: a window with mouse and keyboard navigation (GLFW), for
// interactive viewing. Built only when GLFW is found (PLANET_VIEW_WINDOW);
// headless rendering never needs it.
//
// Navigation: drag with the left mouse button to move over the surface,
// the wheel (or W / S) to descend and climb, the arrow keys (or drag with
// the right button) to turn (heading) and tilt (pitch), Escape or Q to quit.
#pragma once

#include <memory>
#include <string>

#include "camera.h"
#include "renderer.h"

struct GLFWwindow;

namespace planet::view {

/// A window whose OpenGL 4.5 core context is current on the creating thread.
class Window {
 public:
  /// Opens a `width` x `height` window titled `title`. Throws
  /// std::runtime_error when there is no display or no OpenGL 4.5 core
  /// context.
  Window(int width, int height, const std::string& title);
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  /// Whether the user has asked to close the window.
  bool ShouldClose() const;
  /// Shows the renderer's image (scaled to the window) and swaps buffers.
  void Present(Renderer& renderer);
  /// Handles pending events and moves `pose` (over a body whose equatorial
  /// radius is `radius` metres) as the input says, for a frame that took
  /// `seconds`.
  void Navigate(CameraPose& pose, double radius, double fov_y_degrees, double seconds);

 private:
  GLFWwindow* window_ = nullptr;
  double last_x_ = 0, last_y_ = 0, scroll_ = 0;
  bool have_cursor_ = false;
  friend void OnScroll(GLFWwindow*, double, double);
};

}  // namespace planet::view
