#pragma once
// Pinhole camera with radial-tangential distortion (Kalibr's "pinhole-radtan", OpenCV's
// k1, k2, p1, p2), its pose in the world, and the operations every module needs: projection with
// its Jacobian, unprojection, and the apparent radius of a ball.
#include <optional>
#include <string>

#include "rallies/core/types.hpp"

namespace rallies {

enum class CameraKind {
  Event,  ///< asynchronous event camera (Prophesee EVK4-like)
  Frame,  ///< triggered frame camera with a Bayer sensor
};

const char* toString(CameraKind kind);

/// Radial-tangential distortion on normalised coordinates (x, y) = (X/Z, Y/Z):
/// x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2), and symmetrically for y.
struct RadTan {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;

  [[nodiscard]] bool isZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0; }
};

struct CameraModel {
  std::string name;
  CameraKind kind = CameraKind::Event;
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0.0;
  double fy_px = 0.0;
  double cx_px = 0.0;
  double cy_px = 0.0;
  RadTan distortion;
  Pose world_from_camera;      ///< camera frame: x right, y down, z forward
  double frame_rate_hz = 0.0;  ///< frame cameras only
  double exposure_us = 0.0;    ///< frame cameras only
  std::string bayer_pattern;   ///< frame cameras only, e.g. "RGGB"
};

/// Applies the distortion to a normalised point.
Vec2 distort(const RadTan& d, const Vec2& xn);
/// d(distort)/d(xn), 2x2.
Mat2 distortJacobian(const RadTan& d, const Vec2& xn);
/// Inverts `distort` by Gauss-Newton iterations; exact to about 1e-12 inside the image.
Vec2 undistort(const RadTan& d, const Vec2& xd);
/// The same, Newton's method started from `start` (a neighbouring point's answer converges in
/// fewer steps than the default start, xd itself).
Vec2 undistort(const RadTan& d, const Vec2& xd, const Vec2& start);

/// Pixel from normalised (undistorted) coordinates, and back.
Vec2 normalisedToPixel(const CameraModel& cam, const Vec2& xn);
Vec2 pixelToNormalised(const CameraModel& cam, const Vec2& uv_px);

/// Projection of a world point. Empty when the point is not in front of the camera (depth below
/// 1 mm). The pixel may lie outside the image: use `inImage` to test.
std::optional<Vec2> project(const CameraModel& cam, const Vec3& x_world_m);

struct Projection {
  Vec2 uv_px;          ///< distorted pixel coordinates
  Mat23 J_px_per_m;    ///< d(uv)/d(x_world)
  double depth_m = 0;  ///< z in the camera frame
};
std::optional<Projection> projectWithJacobian(const CameraModel& cam, const Vec3& x_world_m);

/// The ray through a pixel, in world coordinates.
struct Ray {
  Vec3 origin_m;
  Vec3 direction;  ///< unit length
};
Ray unproject(const CameraModel& cam, const Vec2& uv_px);

/// True when the pixel lies inside the sensor, at least `margin_px` from its border.
bool inImage(const CameraModel& cam, const Vec2& uv_px, double margin_px = 0.0);
/// True when the point is in front of the camera and projects inside the image.
bool sees(const CameraModel& cam, const Vec3& x_world_m, double margin_px = 0.0);

/// Apparent radius (px) of a sphere of radius `radius_m` centred at `x_world_m`. The exact
/// silhouette is an ellipse; this returns the radius of the circle of equal area in the
/// undistorted pinhole image, sqrt(a b), scaled by the local magnification of the distortion
/// (sqrt of the determinant of its Jacobian). On the optical axis it is f R / sqrt(d^2 - R^2).
/// Returns 0 when the camera is inside the sphere or the sphere is behind the camera.
double apparentRadius(const CameraModel& cam, const Vec3& x_world_m, double radius_m);

/// Checks a camera's fields and throws Error naming the first problem (non-positive focal length
/// or resolution, principal point outside the image, rotation not orthonormal, ...).
void validate(const CameraModel& cam);

}  // namespace rallies
