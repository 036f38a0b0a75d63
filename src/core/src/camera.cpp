#include "rallies/core/camera.hpp"

#include <cmath>
#include <sstream>

#include "rallies/core/error.hpp"

namespace rallies {

const char* toString(CameraKind kind) {
  switch (kind) {
    case CameraKind::Event:
      return "event";
    case CameraKind::Frame:
      return "frame";
  }
  return "unknown";
}

Vec2 distort(const RadTan& d, const Vec2& xn) {
  const double x = xn.x();
  const double y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + d.k1 * r2 + d.k2 * r2 * r2;
  return {x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
          y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y};
}

Mat2 distortJacobian(const RadTan& d, const Vec2& xn) {
  const double x = xn.x();
  const double y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + d.k1 * r2 + d.k2 * r2 * r2;
  const double dradial_dr2 = d.k1 + 2.0 * d.k2 * r2;
  Mat2 J;
  J(0, 0) = radial + x * dradial_dr2 * 2.0 * x + 2.0 * d.p1 * y + d.p2 * 6.0 * x;
  J(0, 1) = x * dradial_dr2 * 2.0 * y + 2.0 * d.p1 * x + d.p2 * 2.0 * y;
  J(1, 0) = y * dradial_dr2 * 2.0 * x + d.p1 * 2.0 * x + 2.0 * d.p2 * y;
  J(1, 1) = radial + y * dradial_dr2 * 2.0 * y + d.p1 * 6.0 * y + 2.0 * d.p2 * x;
  return J;
}

Vec2 undistort(const RadTan& d, const Vec2& xd) {
  return undistort(d, xd, xd);
}

Vec2 undistort(const RadTan& d, const Vec2& xd, const Vec2& start) {
  if (d.isZero()) return xd;
  // Newton's method; the 2 x 2 system solved in closed form.
  Vec2 x = start;
  for (int it = 0; it < 50; ++it) {
    const Vec2 r = distort(d, x) - xd;
    const Mat2 J = distortJacobian(d, x);
    const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
    if (!(std::abs(det) > 1e-300)) break;
    const Vec2 step((J(1, 1) * r.x() - J(0, 1) * r.y()) / det,
                    (J(0, 0) * r.y() - J(1, 0) * r.x()) / det);
    x -= step;
    if (step.squaredNorm() < 1e-30) break;
  }
  return x;
}

Vec2 normalisedToPixel(const CameraModel& cam, const Vec2& xn) {
  const Vec2 xd = distort(cam.distortion, xn);
  return {cam.fx_px * xd.x() + cam.cx_px, cam.fy_px * xd.y() + cam.cy_px};
}

Vec2 pixelToNormalised(const CameraModel& cam, const Vec2& uv_px) {
  const Vec2 xd{(uv_px.x() - cam.cx_px) / cam.fx_px, (uv_px.y() - cam.cy_px) / cam.fy_px};
  return undistort(cam.distortion, xd);
}

namespace {
constexpr double kMinDepthM = 1e-3;
}

std::optional<Vec2> project(const CameraModel& cam, const Vec3& x_world_m) {
  const Vec3 xc = cam.world_from_camera.R.transpose() * (x_world_m - cam.world_from_camera.t);
  if (xc.z() < kMinDepthM) return std::nullopt;
  return normalisedToPixel(cam, Vec2{xc.x() / xc.z(), xc.y() / xc.z()});
}

std::optional<Projection> projectWithJacobian(const CameraModel& cam, const Vec3& x_world_m) {
  const Mat3 Rcw = cam.world_from_camera.R.transpose();
  const Vec3 xc = Rcw * (x_world_m - cam.world_from_camera.t);
  if (xc.z() < kMinDepthM) return std::nullopt;
  const double iz = 1.0 / xc.z();
  const Vec2 xn{xc.x() * iz, xc.y() * iz};
  Mat23 dxn_dxc;
  dxn_dxc << iz, 0, -xc.x() * iz * iz, 0, iz, -xc.y() * iz * iz;
  Mat2 K = Mat2::Zero();
  K(0, 0) = cam.fx_px;
  K(1, 1) = cam.fy_px;
  Projection p;
  p.uv_px = normalisedToPixel(cam, xn);
  p.J_px_per_m = K * distortJacobian(cam.distortion, xn) * dxn_dxc * Rcw;
  p.depth_m = xc.z();
  return p;
}

Ray unproject(const CameraModel& cam, const Vec2& uv_px) {
  const Vec2 xn = pixelToNormalised(cam, uv_px);
  const Vec3 dir_c = Vec3{xn.x(), xn.y(), 1.0}.normalized();
  return Ray{cam.world_from_camera.t, cam.world_from_camera.R * dir_c};
}

bool inImage(const CameraModel& cam, const Vec2& uv_px, double margin_px) {
  return uv_px.x() >= margin_px && uv_px.y() >= margin_px &&
         uv_px.x() <= cam.width_px - margin_px && uv_px.y() <= cam.height_px - margin_px;
}

bool sees(const CameraModel& cam, const Vec3& x_world_m, double margin_px) {
  const auto uv = project(cam, x_world_m);
  return uv && inImage(cam, *uv, margin_px);
}

double apparentRadius(const CameraModel& cam, const Vec3& x_world_m, double radius_m) {
  const Vec3 xc = cam.world_from_camera.R.transpose() * (x_world_m - cam.world_from_camera.t);
  const double d = xc.norm();
  if (d <= radius_m || xc.z() <= 0.0) return 0.0;
  // Silhouette cone of half-angle alpha around the centre ray at angle theta off the axis.
  const double sin_a = radius_m / d;
  const double cos_t = xc.z() / d;
  // Exact silhouette ellipse on the plane z = 1 (cone of half-angle alpha around the centre ray,
  // theta off the optical axis): a = sin(a)cos(a)/(cos^2 t - sin^2 a), b = sin(a)/sqrt(...).
  const double denom = cos_t * cos_t - sin_a * sin_a;
  if (denom <= 1e-12) return 0.0;  // the silhouette is unbounded on the image plane
  const double cos_a = std::sqrt(1.0 - sin_a * sin_a);
  const double a = sin_a * cos_a / denom;
  const double b = sin_a / std::sqrt(denom);
  const double f = std::sqrt(cam.fx_px * cam.fy_px);
  const double r_norm = std::sqrt(a * b);
  const Vec2 xn{xc.x() / xc.z(), xc.y() / xc.z()};
  const double mag = std::sqrt(std::abs(distortJacobian(cam.distortion, xn).determinant()));
  return f * r_norm * mag;
}

void validate(const CameraModel& cam) {
  const std::string who = "camera '" + cam.name + "': ";
  if (cam.name.empty()) throw Error("camera with an empty name");
  if (cam.width_px <= 0 || cam.height_px <= 0) {
    throw Error(who + "resolution must be positive, got " + std::to_string(cam.width_px) + "x" +
                std::to_string(cam.height_px));
  }
  if (!(cam.fx_px > 0.0) || !(cam.fy_px > 0.0) || !std::isfinite(cam.fx_px) ||
      !std::isfinite(cam.fy_px)) {
    std::ostringstream os;
    os << who << "focal lengths must be positive and finite, got fx=" << cam.fx_px
       << " fy=" << cam.fy_px;
    throw Error(os.str());
  }
  if (!(cam.cx_px >= 0.0 && cam.cx_px <= cam.width_px && cam.cy_px >= 0.0 &&
        cam.cy_px <= cam.height_px)) {
    std::ostringstream os;
    os << who << "principal point (" << cam.cx_px << ", " << cam.cy_px << ") lies outside the "
       << cam.width_px << "x" << cam.height_px << " image";
    throw Error(os.str());
  }
  const RadTan& d = cam.distortion;
  if (!std::isfinite(d.k1) || !std::isfinite(d.k2) || !std::isfinite(d.p1) ||
      !std::isfinite(d.p2)) {
    throw Error(who + "distortion coefficients must be finite");
  }
  const Mat3& R = cam.world_from_camera.R;
  const double ortho_err = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (!R.allFinite() || ortho_err > 1e-6) {
    std::ostringstream os;
    os << who << "rotation is not orthonormal (max |R^T R - I| = " << ortho_err << ")";
    throw Error(os.str());
  }
  if (R.determinant() < 0.0) throw Error(who + "rotation has determinant -1 (a reflection)");
  if (!cam.world_from_camera.t.allFinite()) throw Error(who + "position is not finite");
  if (cam.kind == CameraKind::Frame) {
    if (!(cam.frame_rate_hz > 0.0)) throw Error(who + "frame cameras need frame_rate_hz > 0");
    if (!(cam.exposure_us > 0.0) || cam.exposure_us > 1e6 / cam.frame_rate_hz) {
      throw Error(who + "exposure_us must be positive and at most one frame period");
    }
  }
  // The distortion must stay invertible over the image, else unprojection is meaningless: the
  // border's pixels must unproject consistently, and the map must not fold over between the
  // principal point and them (a positive Jacobian determinant all along the way; a strong k1 can
  // bring far-out points back into the image).
  const double w = cam.width_px;
  const double h = cam.height_px;
  for (const Vec2& border : {Vec2{0, 0}, Vec2{w, 0}, Vec2{0, h}, Vec2{w, h}, Vec2{0.5 * w, 0},
                             Vec2{0.5 * w, h}, Vec2{0, 0.5 * h}, Vec2{w, 0.5 * h}}) {
    const Vec2 xn = pixelToNormalised(cam, border);
    bool ok = xn.allFinite() && (normalisedToPixel(cam, xn) - border).norm() <= 1e-3;
    for (int i = 1; ok && i <= 64; ++i) {
      ok = distortJacobian(d, (i / 64.0) * xn).determinant() > 0.0;
    }
    if (!ok) throw Error(who + "distortion is not invertible over the image (it folds over)");
  }
}

}  // namespace rallies
