#include "window.h"

#include <GLFW/glfw3.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace planet::view {

void OnScroll(GLFWwindow* w, double, double dy) {
  static_cast<Window*>(glfwGetWindowUserPointer(w))->scroll_ += dy;
}

Window::Window(int width, int height, const std::string& title) {
  if (!glfwInit()) {
    throw std::runtime_error("cannot open a window (no display?); use --headless to render offscreen");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
  window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (!window_) {
    glfwTerminate();
    throw std::runtime_error("cannot create a window with an OpenGL 4.5 core context");
  }
  glfwMakeContextCurrent(window_);
  glfwSwapInterval(0);
  glfwSetWindowUserPointer(window_, this);
  glfwSetScrollCallback(window_, OnScroll);
}

Window::~Window() {
  glfwDestroyWindow(window_);
  glfwTerminate();
}

bool Window::ShouldClose() const { return glfwWindowShouldClose(window_); }

void Window::Present(Renderer& renderer) {
  int width = 0, height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  renderer.BlitTo(0, width, height);
  glfwSwapBuffers(window_);
}

void Window::Navigate(CameraPose& pose, double radius, double fov_y_degrees, double seconds) {
  glfwPollEvents();
  auto down = [this](int key) { return glfwGetKey(window_, key) == GLFW_PRESS; };
  if (down(GLFW_KEY_ESCAPE) || down(GLFW_KEY_Q)) glfwSetWindowShouldClose(window_, GLFW_TRUE);

  int height = 1, width = 1;
  glfwGetWindowSize(window_, &width, &height);
  double x = 0, y = 0;
  glfwGetCursorPos(window_, &x, &y);
  const double dx = have_cursor_ ? x - last_x_ : 0, dy = have_cursor_ ? y - last_y_ : 0;
  last_x_ = x;
  last_y_ = y;
  have_cursor_ = true;

  // Dragging moves the ground under the cursor by about one pixel's worth
  // of surface at the current altitude.
  const double degrees_per_pixel =
      pose.altitude / radius * (fov_y_degrees / std::max(height, 1));
  const double h = pose.heading * std::numbers::pi / 180;
  if (glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS) {
    // The camera moves against the drag: screen right is (cos h, -sin h)
    // and screen up (sin h, cos h) in (east, north).
    const double east = -dx * std::cos(h) + dy * std::sin(h);
    const double north = dx * std::sin(h) + dy * std::cos(h);
    pose.lat = std::clamp(pose.lat + north * degrees_per_pixel, -89.9, 89.9);
    pose.lon += east * degrees_per_pixel / std::max(std::cos(pose.lat * std::numbers::pi / 180), 0.01);
    pose.lon = std::remainder(pose.lon, 360.0);
  }
  double turn = 0, tilt = 0;
  if (glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS) {
    turn += 0.2 * dx;
    tilt -= 0.2 * dy;
  }
  const double rate = 60 * seconds;  // degrees per second at full key press
  if (down(GLFW_KEY_LEFT) || down(GLFW_KEY_A)) turn -= rate;
  if (down(GLFW_KEY_RIGHT) || down(GLFW_KEY_D)) turn += rate;
  if (down(GLFW_KEY_UP)) tilt += rate;
  if (down(GLFW_KEY_DOWN)) tilt -= rate;
  pose.heading = std::remainder(pose.heading + turn, 360.0);
  pose.pitch = std::clamp(pose.pitch + tilt, -90.0, 90.0);

  double climb = scroll_ * -0.15;
  scroll_ = 0;
  if (down(GLFW_KEY_W)) climb -= seconds;
  if (down(GLFW_KEY_S)) climb += seconds;
  pose.altitude = std::clamp(pose.altitude * std::exp(climb), 10.0, 50 * radius);
}

}  // namespace planet::view
