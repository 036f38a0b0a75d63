#include "rallies/sim/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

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
      h_(cam.height_px),
      ball_edge_coverage_(cam.kind == CameraKind::Event) {
  const std::size_t n = std::size_t(w_) * std::size_t(h_);
  dirs_.resize(n);
  depth_.resize(n);
  bg_luma_.resize(n);
  // Only frame cameras render colour.
  const bool rgb = cam_.kind == CameraKind::Frame;
  if (rgb) bg_rgb_.resize(3 * n);
  const Vec3 o = cam_.world_from_camera.t;
  const Mat3& R = cam_.world_from_camera.R;
  std::vector<RayPrepared> statics;
  statics.reserve(static_.size());
  for (const auto& p : static_) statics.push_back(prepareRays(p, o));
  const Vec3 l = look_.light_dir.normalized();
  for (int y = 0; y < h_; ++y) {
    Vec2 xn = Vec2::Zero();
    for (int x = 0; x < w_; ++x) {
      const std::size_t i = std::size_t(y) * w_ + x;
      // As unproject(), each row's Newton iterations started from the pixel to the left.
      const Vec2 xd{(x + 0.5 - cam_.cx_px) / cam_.fx_px, (y + 0.5 - cam_.cy_px) / cam_.fy_px};
      xn = x == 0 ? undistort(cam_.distortion, xd) : undistort(cam_.distortion, xd, xn);
      const Vec3 d = R * Vec3{xn.x(), xn.y(), 1.0}.normalized();
      dirs_[i] = d.cast<float>();
      // The nearest static primitive by distance alone; only the winner is shaded.
      double best_t = 1e9;
      const RayPrepared* winner = nullptr;
      for (const auto& q : statics) {
        double t = 0;
        if (hitDistance(q, d, best_t, t)) {
          best_t = t;
          winner = &q;
        }
      }
      Vec3 c = Vec3::Zero();
      if (winner) {
        Hit h;
        hitAt(*winner, d, best_t, h);
        c = shade(h, look_, l);
      }
      depth_[i] = winner ? float(best_t) : 1e9f;
      bg_luma_[i] = float(luminance(c));
      if (rgb) {
        for (int k = 0; k < 3; ++k) bg_rgb_[3 * i + k] = float(c[k]);
      }
    }
  }
}

const std::vector<float>& CameraRenderer::backgroundRgb() const {
  if (bg_rgb_.empty()) {
    throw std::logic_error("CameraRenderer: colour is kept for frame cameras only ('" + cam_.name +
                           "' is an event camera)");
  }
  return bg_rgb_;
}

Vec3 CameraRenderer::rayDirection(int x, int y) const {
  return dirs_[std::size_t(y) * w_ + x].cast<double>();
}

PixelRect CameraRenderer::coneRect(const Vec3& c, double r) const {
  const PixelRect all{0, 0, w_, h_};
  const Vec3 to_c = c - cam_.world_from_camera.t;
  const double dist = to_c.norm();
  if (dist <= r) return all;  // the camera is inside the sphere
  // The rays that meet the sphere make a cone around the direction to its centre; pixels on a
  // grid are tested against the cone widened by more than the angle between any pixel's ray and
  // the nearest grid point's (half a cell's diagonal, with room for the lens distortion), and
  // the rectangle of those inside is grown by a cell.
  constexpr int kCell = 32;
  const double margin = 1.5 * kCell / std::min(cam_.fx_px, cam_.fy_px);
  const double half_angle = std::asin(r / dist) + margin;
  if (half_angle >= kPi) return all;
  const double cos_limit = std::cos(half_angle);
  const Eigen::Vector3f axis = (to_c / dist).cast<float>();
  int x0 = w_, y0 = h_, x1 = -1, y1 = -1;
  for (int gy = 0; gy < h_ + kCell - 1; gy += kCell) {
    const int y = std::min(gy, h_ - 1);
    for (int gx = 0; gx < w_ + kCell - 1; gx += kCell) {
      const int x = std::min(gx, w_ - 1);
      if (double(dirs_[std::size_t(y) * w_ + x].dot(axis)) < cos_limit) continue;
      x0 = std::min(x0, x);
      y0 = std::min(y0, y);
      x1 = std::max(x1, x);
      y1 = std::max(y1, y);
    }
  }
  if (x1 < 0) return PixelRect{};
  return PixelRect{x0 - kCell, y0 - kCell, x1 + kCell + 1, y1 + kCell + 1}.intersect(all);
}

PixelRect CameraRenderer::rectOf(const Primitive& p) const {
  Vec3 c;
  double r = 0;
  boundingSphere(p, c, r);
  const Vec3 xc = cam_.world_from_camera.R.transpose() * (c - cam_.world_from_camera.t);
  if (xc.z() < -r) return PixelRect{};
  if (xc.z() < r + 0.05) return coneRect(c, r + 0.05);  // too close to the camera plane
  const auto uv = project(cam_, c);
  if (!uv) return PixelRect{};
  // Radius of the bounding sphere's image, with room for the distortion and a pixel of margin.
  const double rad = 1.15 * std::max(cam_.fx_px, cam_.fy_px) * r / (xc.z() - r) + 2.0;
  PixelRect rect{int(std::floor(uv->x() - rad)), int(std::floor(uv->y() - rad)),
                 int(std::ceil(uv->x() + rad)) + 1, int(std::ceil(uv->y() + rad)) + 1};
  return rect.intersect(PixelRect{0, 0, w_, h_});
}

namespace {

/// A prepared primitive clipped to the rendered rectangle.
struct ActivePrimitive {
  const PreparedPrimitive* pp = nullptr;
  PixelRect rect;
};

bool mayCover(const ActivePrimitive& act, int x, int y) {
  if (x < act.rect.x0 || x >= act.rect.x1 || y < act.rect.y0 || y >= act.rect.y1) return false;
  const PreparedPrimitive& ap = *act.pp;
  if (!ap.segment) return true;
  const Vec2 q(x + 0.5 - ap.a.x(), y + 0.5 - ap.a.y());
  const double s = std::clamp(q.dot(ap.ab) * ap.inv_len2, 0.0, 1.0);
  return (q - s * ap.ab).squaredNorm() <= ap.r2_px;
}

/// The pixel columns [x0, x1) of row y that `ap` may cover: its rectangle's, and for capsules
/// the row's chord through their stadium (convex: the hull of the chords through the two end discs
/// and the band between them), widened by a pixel each side so that it contains every pixel
/// `mayCover` accepts.
void rowSpan(const ActivePrimitive& act, int y, int& x0, int& x1) {
  x0 = act.rect.x0;
  x1 = act.rect.x1;
  const PreparedPrimitive& ap = *act.pp;
  if (!ap.segment) return;
  const double r2 = ap.r2_px;
  const double r = std::sqrt(r2);
  const double qy = y + 0.5 - ap.a.y();
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  const auto disc = [&](double cx, double dy) {
    if (dy * dy > r2) return;
    const double h = std::sqrt(r2 - dy * dy);
    lo = std::min(lo, cx - h);
    hi = std::max(hi, cx + h);
  };
  disc(0.0, qy);
  disc(ap.ab.x(), qy - ap.ab.y());
  // The band: 0 <= q . ab <= |ab|^2 and |q x ab| <= r |ab|, with q = (u, qy); both linear in u.
  const double abx = ap.ab.x(), aby = ap.ab.y();
  const double L2 = abx * abx + aby * aby;
  if (L2 > 1e-12) {
    const double L = std::sqrt(L2);
    double u0 = -std::numeric_limits<double>::infinity();
    double u1 = std::numeric_limits<double>::infinity();
    bool empty = false;
    const auto within = [&](double k, double lo_c, double hi_c) {  // lo_c <= u k <= hi_c
      if (std::abs(k) > 1e-12) {
        double a = lo_c / k, b = hi_c / k;
        if (a > b) std::swap(a, b);
        u0 = std::max(u0, a);
        u1 = std::min(u1, b);
      } else if (lo_c > 0 || hi_c < 0) {
        empty = true;
      }
    };
    within(abx, -qy * aby, L2 - qy * aby);
    within(aby, qy * abx - r * L, qy * abx + r * L);
    if (!empty && u0 <= u1 && std::isfinite(u0) && std::isfinite(u1)) {
      lo = std::min(lo, u0);
      hi = std::max(hi, u1);
    }
  }
  if (!(lo <= hi)) {
    x1 = x0;  // the row misses the stadium
    return;
  }
  // Pixel x is tested at its centre x + 0.5 = a.x + u.
  x0 = std::max(x0, int(std::floor(ap.a.x() + lo - 0.5)) - 1);
  x1 = std::min(x1, int(std::ceil(ap.a.x() + hi - 0.5)) + 2);
}

}  // namespace

void CameraRenderer::prepare(const std::vector<Primitive>& dynamic, PreparedScene& out,
                             const PixelRect* within) const {
  out.prims.clear();
  for (const auto& p : dynamic) {
    const PixelRect r = rectOf(p);
    if (r.empty() || (within && r.intersect(*within).empty())) continue;
    PreparedPrimitive ap;
    ap.p = &p;
    ap.q = prepareRays(p, cam_.world_from_camera.t);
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
    out.prims.push_back(ap);
  }
}

template <typename Background, typename Shade, typename Edge>
void CameraRenderer::render(const PixelRect& rect, const PreparedScene& scene,
                            Background&& background, Shade&& shade_hit, Edge&& edge,
                            bool with_edge) const {
  // Primitives that can touch the rectangle.
  thread_local std::vector<ActivePrimitive> active;
  active.clear();
  for (const auto& pp : scene.prims) {
    const PixelRect r = pp.rect.intersect(rect);
    if (!r.empty()) active.push_back({&pp, r});
  }
  // Per row, the primitives whose span covers it, with their columns.
  struct RowEntry {
    const ActivePrimitive* ap;
    int x0, x1;
  };
  thread_local std::vector<RowEntry> row;
  // A capsule's chord costs a few square roots per row: worth it on long rows (the event cameras'
  // runs of tiles), not on the frame cameras' single 16-pixel tiles.
  const bool chords = rect.width() >= 48;
  const int width = rect.width();
  thread_local std::vector<Vec3> d_store;
  thread_local std::vector<double> t_store;
  thread_local std::vector<int> w_store;
  d_store.resize(std::size_t(width));
  t_store.resize(std::size_t(width));
  w_store.resize(std::size_t(width));
  Vec3* const d_row = d_store.data();
  double* const t_row = t_store.data();
  int* const w_row = w_store.data();
  for (int y = rect.y0; y < rect.y1; ++y) {
    row.clear();
    int lo = rect.x1, hi = rect.x0;  // the columns some primitive may cover
    for (const auto& ap : active) {
      if (y < ap.rect.y0 || y >= ap.rect.y1) continue;
      int x0 = ap.rect.x0, x1 = ap.rect.x1;
      if (chords) rowSpan(ap, y, x0, x1);
      if (x0 < x1) {
        row.push_back({&ap, x0, x1});
        lo = std::min(lo, x0);
        hi = std::max(hi, x1);
      }
    }
    // The background first, then the nearest primitive of each pixel by distance alone,
    // primitive by primitive over its columns (each pixel sees the primitives in the same order
    // as a pixel-by-pixel loop would); only the winner is shaded.
    const std::size_t row0 = std::size_t(y) * w_ + rect.x0;
    const std::size_t out0 = std::size_t(y - rect.y0) * width;
    background(out0, row0, std::size_t(width));
    if (row.empty()) continue;
    if (y + 1 < rect.y1) {
      // The next row most likely needs the same columns: start fetching its rays and depths
      // (tables of the whole sensor, far larger than the caches).
      const std::size_t next = row0 + w_ + std::size_t(lo - rect.x0);
      const int n = hi - lo;
      for (int k = 0; k < n; k += 5) __builtin_prefetch(&dirs_[next + k]);  // 12 B each
      for (int k = 0; k < n; k += 16) __builtin_prefetch(&depth_[next + k]);
    }
    for (int x = lo; x < hi; ++x) {
      const int k = x - rect.x0;
      d_row[k] = dirs_[row0 + k].cast<double>();
      t_row[k] = depth_[row0 + k];
      w_row[k] = -1;
    }
    for (std::size_t e = 0; e < row.size(); ++e) {
      const RowEntry& en = row[e];
      const RayPrepared& q = en.ap->pp->q;
      const int k0 = en.x0 - rect.x0;
      if (chords) {
        // The row's span already bounds the stadium (a pixel wider): the exact test per pixel
        // would cost about as much as the ray test it saves at the span's ends.
        nearestHits(q, &d_row[k0], en.x1 - en.x0, &t_row[k0], &w_row[k0], int(e));
        continue;
      }
      for (int x = en.x0; x < en.x1; ++x) {
        const int k = x - rect.x0;
        if (!mayCover(*en.ap, x, y)) continue;
        double t = 0;
        if (hitDistance(q, d_row[k], t_row[k], t)) {
          t_row[k] = t;
          w_row[k] = int(e);
        }
      }
    }
    for (int k = lo - rect.x0; k < hi - rect.x0; ++k) {
      if (w_row[k] < 0) continue;
      Hit best;
      hitAt(row[std::size_t(w_row[k])].ap->pp->q, d_row[k], t_row[k], best);
      shade_hit(out0 + std::size_t(k), best);
    }
    if (!with_edge) continue;
    for (std::size_t e = 0; e < row.size(); ++e) {
      const RowEntry& en = row[e];
      const Primitive& p = *en.ap->pp->p;
      if (p.kind != Primitive::Kind::Sphere || p.texture != Texture::BallDots) continue;
      const RayPrepared& q = en.ap->pp->q;
      const double D2 = q.oa.squaredNorm();
      const double R = p.radius_m;
      if (!(D2 > R * R * 1.0001)) continue;              // the camera inside or at the ball
      const double beta = std::asin(R / std::sqrt(D2));  // the silhouette's angular radius
      const double tan_beta = std::tan(beta);
      // A pixel is at most this much of tan(angle) across (the widest pixel of a distorted
      // image is well under twice the centre's): pixels further from the outline are skipped
      // before the exact test.
      const double band = 2.0 * (1.0 + tan_beta * tan_beta) / std::min(cam_.fx_px, cam_.fy_px);
      for (int x = en.x0; x < en.x1; ++x) {
        const int k = x - rect.x0;
        const Vec3& d = d_row[k];
        const double s = -q.oa.dot(d);
        if (!(s > 0)) continue;
        const double rho = std::sqrt(std::max(0.0, D2 - s * s));
        if (std::abs(rho / s - tan_beta) > band) continue;
        // The pixel's angular size from its neighbour's ray (both in this row's table).
        const int kn = x + 1 < hi ? k + 1 : k - 1;
        const double pixel_rad =
            (kn >= lo - rect.x0 && kn < hi - rect.x0) ? (d_row[kn] - d).norm() : 1.0 / cam_.fx_px;
        const double sd_px = (std::atan2(rho, s) - beta) / pixel_rad;
        const double c = 0.5 - sd_px;
        if (!(c > 0.0 && c < 1.0)) continue;
        const bool ball_wins = w_row[k] == int(e);
        Hit limb;
        if (!ball_wins) {
          if (!(s < t_row[k])) continue;  // something nearer hides the ball's outline
          limbHit(q, d, limb);
        }
        edge(out0 + std::size_t(k), row0 + std::size_t(k), c, ball_wins, limb);
      }
    }
  }
}

void CameraRenderer::renderLuma(const PixelRect& rect, const std::vector<Primitive>& dynamic,
                                float* out) const {
  thread_local PreparedScene scene;
  prepare(dynamic, scene);
  renderLuma(rect, scene, out);
}

void CameraRenderer::renderRgb(const PixelRect& rect, const std::vector<Primitive>& dynamic,
                               float* out) const {
  thread_local PreparedScene scene;
  prepare(dynamic, scene);
  renderRgb(rect, scene, out);
}

void CameraRenderer::renderLuma(const PixelRect& rect, const PreparedScene& scene,
                                float* out) const {
  const Vec3 l = look_.light_dir.normalized();  // once, not per pixel
  const float* const bg = bg_luma_.data();
  render(
      rect, scene,
      [out, bg](std::size_t k, std::size_t i, std::size_t n) { std::copy_n(bg + i, n, out + k); },
      [&](std::size_t k, const Hit& hit) { out[k] = float(luminance(shade(hit, look_, l))); },
      [&](std::size_t k, std::size_t i, double c, bool ball_wins, const Hit& limb) {
        const double other = ball_wins ? double(bg[i]) : double(out[k]);
        const double ball = ball_wins ? double(out[k]) : luminance(shade(limb, look_, l));
        out[k] = float(c * ball + (1.0 - c) * other);
      },
      ball_edge_coverage_);
}

void CameraRenderer::renderRgb(const PixelRect& rect, const PreparedScene& scene,
                               float* out) const {
  const float* const bg = backgroundRgb().data();  // throws for an event camera
  const Vec3 l = look_.light_dir.normalized();
  render(
      rect, scene,
      [out, bg](std::size_t k, std::size_t i, std::size_t n) {
        std::copy_n(bg + 3 * i, 3 * n, out + 3 * k);
      },
      [&](std::size_t k, const Hit& hit) {
        const Vec3 rgb = shade(hit, look_, l);
        for (int c = 0; c < 3; ++c) out[3 * k + c] = float(rgb[c]);
      },
      [](std::size_t, std::size_t, double, bool, const Hit&) {}, false);
}

DynamicScene::DynamicScene(const Rally& rally, std::vector<PlayerAnimator> players, LabLook look,
                           std::vector<RobotAnimator> robots, std::vector<WalkerAnimator> walkers)
    : rally_(&rally),
      players_(std::move(players)),
      look_(look),
      robots_(std::move(robots)),
      walkers_(std::move(walkers)) {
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
  if (look_.ball_dots) ball.texture = Texture::BallDots;
  ball.orientation = ballOrientation(t_s);
  out.push_back(ball);
}

void DynamicScene::playerPrimitives(double t_s, std::vector<Primitive>& out) const {
  for (std::size_t i = 0; i < players_.size(); ++i) {
    players_[i].primitives(t_s, int(i) + 1, out);
  }
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    robots_[i].primitives(t_s, int(players_.size() + i) + 1, out);
  }
  for (std::size_t i = 0; i < walkers_.size(); ++i) {
    walkers_[i].primitives(t_s, int(players_.size() + robots_.size() + i) + 1, out);
  }
}

void DynamicScene::primitives(double t_s, std::vector<Primitive>& out) const {
  ballPrimitives(t_s, out);
  playerPrimitives(t_s, out);
}

}  // namespace rallies::sim
