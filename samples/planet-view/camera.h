// planet-view: the camera, its pose on the body, and the scripted fly-through.
//
// A pose is geodetic: the camera stands at (lat, lon) degrees, `altitude`
// metres above the ellipsoid along its normal, and looks along `heading`
// (degrees clockwise from north) and `pitch` (degrees above the local
// horizontal plane; -90 looks straight down). Its local frame is
// east-north-up at that place (up = the ellipsoid normal); the view's up
// vector is the forward direction's pitch turned by +90 degrees, so at
// pitch -90 the top of the image points along the heading.
//
// Pixel (i, j) of a W x H image (i right, j down, pixel-is-area: centre at
// i + 0.5, j + 0.5) sees along
//   forward + x tan(fov_y / 2) (W / H) right + y tan(fov_y / 2) up,
//   x = 2 (i + 0.5) / W - 1,  y = 1 - 2 (j + 0.5) / H,
// a perspective projection with a vertical field of view fov_y. Depth is
// reversed (1 at the near plane, 0 at infinity) with no far plane.
// All of it is ECEF (coords.h step 2), metres, in double precision.
#pragma once

#include <array>
#include <glm/glm.hpp>

#include "planet/body.h"

namespace planet::view {

/// Where the camera is and where it looks (see the header comment).
struct CameraPose {
  double lat = 0, lon = 0;     ///< geodetic degrees
  double altitude = 1.6e7;     ///< metres above the ellipsoid
  double heading = 0;          ///< degrees clockwise from north
  double pitch = -90;          ///< degrees above the horizontal; -90 straight down
};

/// A plane n . x + d >= 0 on the inside, ECEF metres (n unit length).
struct Plane {
  glm::dvec3 normal{0, 0, 1};
  double d = 0;
  /// Signed distance of `p` from the plane, metres (positive inside).
  double Distance(const glm::dvec3& p) const { return glm::dot(normal, p) + d; }
};

/// A camera of a W x H image in ECEF, from a pose on a body.
class Camera {
 public:
  /// The camera at `pose` over `body`, `width` x `height` pixels, vertical
  /// field of view `fov_y_degrees` in (0, 180), near plane `near` metres.
  Camera(const Body& body, const CameraPose& pose, int width, int height,
         double fov_y_degrees = 45, double near = 1);

  const CameraPose& pose() const { return pose_; }
  int width() const { return width_; }
  int height() const { return height_; }
  /// Eye position, ECEF metres.
  const glm::dvec3& eye() const { return eye_; }
  /// Unit view directions in ECEF: forward, image right, image up.
  const glm::dvec3& forward() const { return forward_; }
  const glm::dvec3& right() const { return right_; }
  const glm::dvec3& up() const { return up_; }

  /// Eye-relative view-projection matrix: takes (p - eye) for an ECEF point
  /// p to clip space (reversed depth, OpenGL's [-1, 1] x and y, clip
  /// control's [0, 1] depth).
  glm::dmat4 ViewProjection() const;

  /// The unit direction (ECEF) through the centre of pixel (i, j) plus the
  /// sub-pixel offset (dx, dy) in [0, 1) (0.5, 0.5 is the centre).
  glm::dvec3 PixelRay(int i, int j, double dx = 0.5, double dy = 0.5) const;

  /// Pixels per radian at the image centre: H / (2 tan(fov_y / 2)). An
  /// object of size s at distance r covers about s / r times this.
  double PixelsPerRadian() const { return pixels_per_radian_; }

  /// The four side planes and the near plane of the view frustum, inside
  /// positive.
  const std::array<Plane, 5>& frustum() const { return frustum_; }

 private:
  CameraPose pose_;
  int width_, height_;
  double tan_half_fov_, near_, pixels_per_radian_;
  glm::dvec3 eye_, forward_, right_, up_;
  std::array<Plane, 5> frustum_;
};

/// The pose at fraction `t` in [0, 1] of the fly-through from `start`: along
/// the great circle (of the ellipsoid normals) that leaves the start place
/// with the start heading, `arc_degrees` of arc in all, the heading
/// following the track, the pitch kept, and the altitude going
/// geometrically from start.altitude to `end_altitude`.
CameraPose FlyThroughPose(const CameraPose& start, double arc_degrees, double end_altitude,
                          double t);

}  // namespace planet::view
