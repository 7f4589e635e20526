#include "camera.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace planet::view {
namespace {

constexpr double kDegree = std::numbers::pi / 180;

struct LocalFrame {
  glm::dvec3 east, north, up;
};

// East, north and the ellipsoid normal at geodetic (lat, lon) degrees.
LocalFrame EastNorthUp(double lat, double lon) {
  const double sl = std::sin(lat * kDegree), cl = std::cos(lat * kDegree);
  const double so = std::sin(lon * kDegree), co = std::cos(lon * kDegree);
  return {{-so, co, 0}, {-sl * co, -sl * so, cl}, {cl * co, cl * so, sl}};
}

// The view direction at `heading` (clockwise from north) and `pitch` (above
// the horizontal), degrees, in `frame`.
glm::dvec3 Direction(const LocalFrame& frame, double heading, double pitch) {
  const double h = heading * kDegree, p = pitch * kDegree;
  const glm::dvec3 level = std::sin(h) * frame.east + std::cos(h) * frame.north;
  return std::cos(p) * level + std::sin(p) * frame.up;
}

Plane PlaneThrough(const glm::dvec3& point, const glm::dvec3& normal) {
  const glm::dvec3 n = glm::normalize(normal);
  return {n, -glm::dot(n, point)};
}

}  // namespace

Camera::Camera(const Body& body, const CameraPose& pose, int width, int height,
               double fov_y_degrees, double near)
    : pose_(pose), width_(width), height_(height), near_(near) {
  if (width < 1 || height < 1) throw std::invalid_argument("the image needs at least 1 x 1 pixels");
  if (!(fov_y_degrees > 0 && fov_y_degrees < 180)) {
    throw std::invalid_argument("the field of view must lie in (0, 180) degrees");
  }
  tan_half_fov_ = std::tan(0.5 * fov_y_degrees * kDegree);
  pixels_per_radian_ = height / (2 * tan_half_fov_);
  const Vec3 e = body.GeodeticToEcef(pose.lat, pose.lon, pose.altitude);
  eye_ = {e.x, e.y, e.z};
  const LocalFrame frame = EastNorthUp(pose.lat, pose.lon);
  forward_ = Direction(frame, pose.heading, pose.pitch);
  up_ = Direction(frame, pose.heading, pose.pitch + 90);
  right_ = glm::cross(forward_, up_);

  const double tx = tan_half_fov_ * width / height, ty = tan_half_fov_;
  frustum_ = {
      PlaneThrough(eye_, tx * forward_ + right_),  // left
      PlaneThrough(eye_, tx * forward_ - right_),  // right
      PlaneThrough(eye_, ty * forward_ + up_),     // bottom
      PlaneThrough(eye_, ty * forward_ - up_),     // top
      PlaneThrough(eye_ + near_ * forward_, forward_),
  };
}

glm::dmat4 Camera::ViewProjection() const {
  // View: rows right, up, -forward (OpenGL's camera looks down -z).
  glm::dmat4 view(1.0);
  for (int c = 0; c < 3; ++c) {
    view[c][0] = right_[c];
    view[c][1] = up_[c];
    view[c][2] = -forward_[c];
  }
  // Reversed-depth infinite perspective: z_clip = near, w_clip = -z_eye, so
  // depth = near / distance along the view axis.
  const double tx = tan_half_fov_ * width_ / height_, ty = tan_half_fov_;
  glm::dmat4 proj(0.0);
  proj[0][0] = 1 / tx;
  proj[1][1] = 1 / ty;
  proj[3][2] = near_;
  proj[2][3] = -1;
  return proj * view;
}

glm::dvec3 Camera::PixelRay(int i, int j, double dx, double dy) const {
  const double x = 2 * (i + dx) / width_ - 1, y = 1 - 2 * (j + dy) / height_;
  const double tx = tan_half_fov_ * width_ / height_, ty = tan_half_fov_;
  return glm::normalize(forward_ + x * tx * right_ + y * ty * up_);
}

CameraPose FlyThroughPose(const CameraPose& start, double arc_degrees, double end_altitude,
                          double t) {
  const LocalFrame f0 = EastNorthUp(start.lat, start.lon);
  const double h = start.heading * kDegree;
  const glm::dvec3 track0 = std::sin(h) * f0.east + std::cos(h) * f0.north;
  const double theta = t * arc_degrees * kDegree;
  const glm::dvec3 up = std::cos(theta) * f0.up + std::sin(theta) * track0;
  const glm::dvec3 track = -std::sin(theta) * f0.up + std::cos(theta) * track0;
  CameraPose pose = start;
  pose.lat = std::asin(std::clamp(up.z, -1.0, 1.0)) / kDegree;
  pose.lon = std::atan2(up.y, up.x) / kDegree;
  const LocalFrame f = EastNorthUp(pose.lat, pose.lon);
  pose.heading = std::atan2(glm::dot(track, f.east), glm::dot(track, f.north)) / kDegree;
  pose.altitude = start.altitude * std::pow(end_altitude / start.altitude, t);
  return pose;
}

}  // namespace planet::view
