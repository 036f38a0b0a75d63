#include "rallies/sim/render.hpp"

#include <algorithm>
#include <cmath>

namespace rallies::sim {

PixelRect PixelRect::unite(const PixelRect& o) const {
  if (empty()) return o;
  if (o.empty()) return *this;
  return {std::min(x0, o.x0), std::min(y0, o.y0), std::max(x1, o.x1), std::max(y1, o.y1)};
}

PixelRect PixelRect::intersect(const PixelRect& o) const {
  PixelRect r{std::max(x0, o.x0), std::max(y0, o.y0), std::min(x1, o.x1), std::min(y1, o.y1)};
  if (r.empty()) return PixelRect{};
  return r;
}

CameraRenderer::CameraRenderer(const CameraModel& cam, std::vector<Primitive> static_scene,
                               LabLook look)
    : cam_(cam),
      static_(std::move(static_scene)),
      look_(look),
      w_(cam.width_px),
      h_(cam.height_px) {
  const std::size_t n = std::size_t(w_) * std::size_t(h_);
  dirs_.resize(n);
  depth_.resize(n);
  bg_luma_.resize(n);
  bg_rgb_.resize(3 * n);
  const Vec3 o = cam_.world_from_camera.t;
  for (int y = 0; y < h_; ++y) {
    for (int x = 0; x < w_; ++x) {
      const std::size_t i = std::size_t(y) * w_ + x;
      const Vec3 d = unproject(cam_, Vec2(x + 0.5, y + 0.5)).direction;
      dirs_[i] = d.cast<float>();
      Hit best;
      best.t = 1e9;
      best.rgb = Vec3::Zero();
      bool any = false;
      for (const auto& p : static_) {
        Hit h;
        if (intersect(p, o, d, best.t, h)) {
          best = h;
          any = true;
        }
      }
      const Vec3 rgb = any ? shade(best, look_) : Vec3::Zero();
      depth_[i] = any ? float(best.t) : 1e9f;
      bg_luma_[i] = float(luminance(rgb));
      for (int c = 0; c < 3; ++c) bg_rgb_[3 * i + c] = float(rgb[c]);
    }
  }
}

Vec3 CameraRenderer::rayDirection(int x, int y) const {
  return dirs_[std::size_t(y) * w_ + x].cast<double>();
}

PixelRect CameraRenderer::rectOf(const Primitive& p) const {
  Vec3 c;
  double r = 0;
  boundingSphere(p, c, r);
  const Vec3 xc = cam_.world_from_camera.R.transpose() * (c - cam_.world_from_camera.t);
  if (xc.z() < -r) return PixelRect{};
  if (xc.z() < r + 0.05) return PixelRect{0, 0, w_, h_};  // too close to bound tightly
  const auto uv = project(cam_, c);
  if (!uv) return PixelRect{};
  // Radius of the bounding sphere's image, with room for the distortion and a pixel of margin.
  const double rad = 1.15 * std::max(cam_.fx_px, cam_.fy_px) * r / (xc.z() - r) + 2.0;
  PixelRect rect{int(std::floor(uv->x() - rad)), int(std::floor(uv->y() - rad)),
                 int(std::ceil(uv->x() + rad)) + 1, int(std::ceil(uv->y() + rad)) + 1};
  return rect.intersect(PixelRect{0, 0, w_, h_});
}

namespace {

/// A primitive that can touch the rendered rectangle, with a cheap 2D test: its pixel rectangle,
/// and for capsules the projected axis and a conservative pixel radius.
struct ActivePrimitive {
  const Primitive* p = nullptr;
  PixelRect rect;
  bool segment = false;
  Vec2 a = Vec2::Zero();
  Vec2 ab = Vec2::Zero();
  double inv_len2 = 0;
  double r2_px = 0;
};

bool mayCover(const ActivePrimitive& ap, int x, int y) {
  if (x < ap.rect.x0 || x >= ap.rect.x1 || y < ap.rect.y0 || y >= ap.rect.y1) return false;
  if (!ap.segment) return true;
  const Vec2 q(x + 0.5 - ap.a.x(), y + 0.5 - ap.a.y());
  const double s = std::clamp(q.dot(ap.ab) * ap.inv_len2, 0.0, 1.0);
  return (q - s * ap.ab).squaredNorm() <= ap.r2_px;
}

}  // namespace

template <typename Out>
void CameraRenderer::render(const PixelRect& rect, const std::vector<Primitive>& dynamic,
                            Out&& out) const {
  // Primitives that can touch the rectangle.
  thread_local std::vector<ActivePrimitive> active;
  active.clear();
  for (const auto& p : dynamic) {
    const PixelRect r = rectOf(p).intersect(rect);
    if (r.empty()) continue;
    ActivePrimitive ap;
    ap.p = &p;
    ap.rect = r;
    if (p.kind == Primitive::Kind::Capsule && cam_.distortion.isZero()) {
      // Without distortion a capsule's image lies within its projected axis swept by the image
      // radius of its nearest end cap (plus a pixel of margin).
      const auto ua = projectWithJacobian(cam_, p.a);
      const auto ub = projectWithJacobian(cam_, p.b);
      if (ua && ub && std::min(ua->depth_m, ub->depth_m) > 2.0 * p.radius_m) {
        const double z = std::min(ua->depth_m, ub->depth_m) - p.radius_m;
        const double rad = std::max(cam_.fx_px, cam_.fy_px) * p.radius_m / z * 1.05 + 1.5;
        ap.segment = true;
        ap.a = ua->uv_px;
        ap.ab = ub->uv_px - ua->uv_px;
        const double l2 = ap.ab.squaredNorm();
        ap.inv_len2 = l2 > 1e-12 ? 1.0 / l2 : 0.0;
        ap.r2_px = rad * rad;
      }
    } else if (p.kind == Primitive::Kind::Capsule) {
      // With distortion, bound the axis through its distorted end points with a wider margin.
      const auto ua = projectWithJacobian(cam_, p.a);
      const auto ub = projectWithJacobian(cam_, p.b);
      if (ua && ub && std::min(ua->depth_m, ub->depth_m) > 2.0 * p.radius_m) {
        const double z = std::min(ua->depth_m, ub->depth_m) - p.radius_m;
        const Vec3 mid = 0.5 * (p.a + p.b);
        const auto um = project(cam_, mid);
        const double bow = um ? (*um - 0.5 * (ua->uv_px + ub->uv_px)).norm() : 1e9;
        const double rad =
            1.15 * std::max(cam_.fx_px, cam_.fy_px) * p.radius_m / z + 2.0 + 2.0 * bow;
        ap.segment = true;
        ap.a = ua->uv_px;
        ap.ab = ub->uv_px - ua->uv_px;
        const double l2 = ap.ab.squaredNorm();
        ap.inv_len2 = l2 > 1e-12 ? 1.0 / l2 : 0.0;
        ap.r2_px = rad * rad;
      }
    }
    active.push_back(ap);
  }
  const Vec3 o = cam_.world_from_camera.t;
  for (int y = rect.y0; y < rect.y1; ++y) {
    for (int x = rect.x0; x < rect.x1; ++x) {
      const std::size_t i = std::size_t(y) * w_ + x;
      Hit best;
      best.t = depth_[i];
      bool any = false;
      for (const auto& ap : active) {
        if (!mayCover(ap, x, y)) continue;
        Hit h;
        if (intersect(*ap.p, o, dirs_[i].cast<double>(), best.t, h)) {
          best = h;
          any = true;
        }
      }
      const std::size_t k = std::size_t(y - rect.y0) * rect.width() + (x - rect.x0);
      out(k, i, any ? &best : nullptr);
    }
  }
}

void CameraRenderer::renderLuma(const PixelRect& rect, const std::vector<Primitive>& dynamic,
                                float* out) const {
  render(rect, dynamic, [&](std::size_t k, std::size_t i, const Hit* hit) {
    out[k] = hit ? float(luminance(shade(*hit, look_))) : bg_luma_[i];
  });
}

void CameraRenderer::renderRgb(const PixelRect& rect, const std::vector<Primitive>& dynamic,
                               float* out) const {
  render(rect, dynamic, [&](std::size_t k, std::size_t i, const Hit* hit) {
    if (hit) {
      const Vec3 rgb = shade(*hit, look_);
      for (int c = 0; c < 3; ++c) out[3 * k + c] = float(rgb[c]);
    } else {
      for (int c = 0; c < 3; ++c) out[3 * k + c] = bg_rgb_[3 * i + c];
    }
  });
}

DynamicScene::DynamicScene(const Rally& rally, std::vector<PlayerAnimator> players, LabLook look)
    : rally_(&rally), players_(std::move(players)), look_(look) {
  const auto& samples = rally.trajectory.samples();
  orientation_.resize(samples.size());
  Mat3 R = Mat3::Identity();
  for (std::size_t k = 0; k < samples.size(); ++k) {
    if (k > 0) {
      const double dt = samples[k].t_s - samples[k - 1].t_s;
      const Vec3 w = samples[k - 1].state.w_radps;
      const double angle = w.norm() * dt;
      if (angle > 0) R = Eigen::AngleAxisd(angle, w.normalized()).toRotationMatrix() * R;
    }
    orientation_[k] = R;
  }
}

Mat3 DynamicScene::ballOrientation(double t_s) const {
  const auto& samples = rally_->trajectory.samples();
  if (samples.empty()) return Mat3::Identity();
  auto it = std::upper_bound(samples.begin(), samples.end(), t_s,
                             [](double t, const TrajectorySample& s) { return t < s.t_s; });
  const std::size_t k = it == samples.begin() ? 0 : std::size_t(it - samples.begin()) - 1;
  const Vec3 w = samples[k].state.w_radps;
  const double angle = w.norm() * std::max(0.0, t_s - samples[k].t_s);
  if (angle <= 0) return orientation_[k];
  return Eigen::AngleAxisd(angle, w.normalized()).toRotationMatrix() * orientation_[k];
}

void DynamicScene::ballPrimitives(double t_s, std::vector<Primitive>& out) const {
  const auto& traj = rally_->trajectory;
  if (traj.empty() || t_s < traj.startTime() || t_s > traj.endTime()) return;
  const auto s = traj.stateAt(t_s);
  Primitive ball = sphere(s.p_m, traj.flight().radius_m, look_.ball_rgb, 0);
  ball.texture = Texture::BallDots;
  ball.orientation = ballOrientation(t_s);
  out.push_back(ball);
}

void DynamicScene::playerPrimitives(double t_s, std::vector<Primitive>& out) const {
  for (std::size_t i = 0; i < players_.size(); ++i) {
    players_[i].primitives(t_s, int(i) + 1, out);
  }
}

void DynamicScene::primitives(double t_s, std::vector<Primitive>& out) const {
  ballPrimitives(t_s, out);
  playerPrimitives(t_s, out);
}

}  // namespace rallies::sim
