#include "rallies/detect/baseline_alberico.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "rallies/core/error.hpp"

namespace rallies::detect {
namespace {

constexpr std::array<float, 7> kTaps = {2, 22, 97, 159, 97, 22, 2};

// Convex hull (Andrew's monotone chain) of `pts` (sorted in place), counter-clockwise, without
// collinear points.
void convexHull(std::vector<std::array<double, 2>>& pts, std::vector<std::array<double, 2>>& hull) {
  hull.clear();
  std::sort(pts.begin(), pts.end());
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) {
    hull = pts;
    return;
  }
  const auto cross = [](const std::array<double, 2>& o, const std::array<double, 2>& a,
                        const std::array<double, 2>& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  };
  hull.resize(2 * pts.size());
  std::size_t k = 0;
  for (const auto& p : pts) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = pts.size() - 1, lo = k + 1; i > 0; --i) {
    const auto& p = pts[i - 1];
    while (k >= lo && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  hull.resize(k - 1);
}

// Area and perimeter of a polygon.
std::array<double, 2> areaPerimeter(const std::vector<std::array<double, 2>>& poly) {
  double a = 0, p = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const auto& u = poly[i];
    const auto& v = poly[(i + 1) % poly.size()];
    a += u[0] * v[1] - v[0] * u[1];
    p += std::hypot(v[0] - u[0], v[1] - u[1]);
  }
  return {std::abs(a) / 2.0, p};
}

// Algebraic least-squares circle (Kasa): x^2 + y^2 + D x + E y + F = 0.
std::optional<std::array<double, 3>> fitCircle(const std::vector<std::array<double, 2>>& pts) {
  if (pts.size() < 3) return std::nullopt;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector3d row(p[0], p[1], 1.0);
    a += row * row.transpose();
    b -= row * (p[0] * p[0] + p[1] * p[1]);
  }
  const Eigen::Vector3d s = a.colPivHouseholderQr().solve(b);
  if (!s.allFinite()) return std::nullopt;
  const double cx = -s[0] / 2, cy = -s[1] / 2, r2 = cx * cx + cy * cy - s[2];
  if (!(r2 > 0)) return std::nullopt;
  return std::array<double, 3>{cx, cy, std::sqrt(r2)};
}

}  // namespace

AlbericoTracker::AlbericoTracker(SensorGeometry sensor, AlbericoConfig config)
    : sensor_(sensor), config_(config), window_(config.batch_us), motion_(config.velocity_span_us) {
  if (!sensor.valid()) throw Error("Alberico et al.: invalid sensor size");
  if (config.batch_us <= 0 || config.roi_half_size_px < 1 || !(config.dbscan_eps > 0) ||
      config.sub_windows < 1)
    throw Error("Alberico et al.: batch, window, eps and sub-windows must be positive");
}

void AlbericoTracker::placeRoi(double x_px, double y_px) {
  cx_ = x_px;
  cy_ = y_px;
  has_roi_ = placed_ = true;
}

bool AlbericoTracker::initialise(std::span<const Event> events, TimeUs t_us,
                                 const Detection* hint) {
  window_ = repr::EventWindow(config_.batch_us);
  motion_.clear();
  last_.reset();
  has_roi_ = placed_ = false;
  accept(events);
  if (hint) placeRoi(hint->x_px, hint->y_px);
  return detect(t_us, hint == nullptr).has_value();
}

void AlbericoTracker::accept(std::span<const Event> events) {
  window_.accept(events);
}

std::optional<Detection> AlbericoTracker::generate(TimeUs t_us) {
  if (!placed_ && last_) {  // follow the last detection
    cx_ = last_->x_px + last_->vx_px_per_ms * double(t_us - last_->t_us) / 1000.0;
    cy_ = last_->y_px + last_->vy_px_per_ms * double(t_us - last_->t_us) / 1000.0;
  }
  if (!has_roi_) return std::nullopt;
  return detect(t_us, false);
}

std::optional<Detection> AlbericoTracker::detect(TimeUs t_us, bool full_sensor) {
  placed_ = false;
  const std::span<const Event> events = window_.advanceTo(std::max(t_us, window_.end_us()));
  int x0 = 0, y0 = 0, x1 = sensor_.width_px, y1 = sensor_.height_px;
  const int h = config_.roi_half_size_px;
  if (!full_sensor) {
    const int x = int(std::lround(cx_)), y = int(std::lround(cy_));
    x0 = std::max(0, x - h);
    y0 = std::max(0, y - h);
    x1 = std::min(sensor_.width_px, x + h + 1);
    y1 = std::min(sensor_.height_px, y + h + 1);
  }
  const int bw = x1 - x0, bh = y1 - y0;
  if (bw <= 0 || bh <= 0) return std::nullopt;
  const auto n = std::size_t(bw) * std::size_t(bh);

  // Mean-timestamp image, timestamps normalised to [0, 1] over the batch.
  sum_t_.assign(n, 0.0f);
  count_.assign(n, 0);
  const double t0 = double(t_us - config_.batch_us);
  for (const Event& e : events) {
    const int x = int(e.x) - x0, y = int(e.y) - y0;
    if (x < 0 || y < 0 || x >= bw || y >= bh || e.t_us > t_us) continue;
    const std::size_t i = std::size_t(y) * std::size_t(bw) + std::size_t(x);
    sum_t_[i] += float((double(e.t_us) - t0) / double(config_.batch_us));
    if (count_[i] < 65535) ++count_[i];
  }
  img_.assign(n, 0.0f);
  for (std::size_t i = 0; i < n; ++i)
    if (count_[i] > 0) img_[i] = sum_t_[i] / float(count_[i]);

  // Separable 7-tap smoothing, zero outside the box.
  float tap_sum = 0;
  for (float v : kTaps) tap_sum += v;
  tmp_.assign(n, 0.0f);
  for (int y = 0; y < bh; ++y)
    for (int x = 0; x < bw; ++x) {
      float s = 0;
      for (int k = -3; k <= 3; ++k) {
        const int xx = x + k;
        if (xx >= 0 && xx < bw) s += kTaps[std::size_t(k + 3)] * img_[std::size_t(y * bw + xx)];
      }
      tmp_[std::size_t(y * bw + x)] = s / tap_sum;
    }
  // Threshold the vertical pass directly: points are pixels with events whose smoothed value
  // reaches the threshold, at their own mean timestamp.
  points_.clear();
  for (int y = 0; y < bh; ++y)
    for (int x = 0; x < bw; ++x) {
      const std::size_t i = std::size_t(y * bw + x);
      if (count_[i] == 0) continue;
      float s = 0;
      for (int k = -3; k <= 3; ++k) {
        const int yy = y + k;
        if (yy >= 0 && yy < bh) s += kTaps[std::size_t(k + 3)] * tmp_[std::size_t(yy * bw + x)];
      }
      if (s / tap_sum >= float(config_.threshold))
        points_.push_back({float(x0 + x), float(y0 + y), img_[i]});
    }
  if (points_.empty()) return std::nullopt;

  const double side = double(2 * h + 1);  // W = H = the window's size (also on the full sensor)
  dbscan(bw, bh, config_.dbscan_eps * side);
  int clusters = 0;
  for (int l : labels_) clusters = std::max(clusters, l + 1);

  // The most circular cluster within bounds.
  const double a_min = kPi * config_.r_min_px * config_.r_min_px;
  const double a_max = kPi * config_.r_max_px * config_.r_max_px;
  const double p_min = 2 * kPi * config_.r_min_px, p_max = 2 * kPi * config_.r_max_px;
  int best = -1;
  double best_circ = config_.min_circularity;
  for (int c = 0; c < clusters; ++c) {
    hull_in_.clear();
    for (std::size_t i = 0; i < points_.size(); ++i)
      if (labels_[i] == c) hull_in_.push_back({points_[i].x, points_[i].y});
    if (int(hull_in_.size()) < config_.min_cluster_points) continue;
    convexHull(hull_in_, hull_);
    if (hull_.size() < 3) continue;
    const auto [a, p] = areaPerimeter(hull_);
    if (a < a_min || a > a_max || p < p_min || p > p_max) continue;
    const double circ = 4 * kPi * a / (p * p);
    if (circ >= best_circ) {
      best_circ = circ;
      best = c;
    }
  }
  if (best < 0) return std::nullopt;

  // Circle through the hull of the newest time slice (the whole cluster when it is too small).
  float tmin = 1, tmax = 0;
  for (std::size_t i = 0; i < points_.size(); ++i)
    if (labels_[i] == best) {
      tmin = std::min(tmin, points_[i].t);
      tmax = std::max(tmax, points_[i].t);
    }
  const double slice =
      double(tmax - tmin) * (1.0 - 1.0 / double(config_.sub_windows)) + double(tmin);
  std::optional<std::array<double, 3>> circle;
  for (int pass = 0; pass < 2 && !circle; ++pass) {
    hull_in_.clear();
    for (std::size_t i = 0; i < points_.size(); ++i)
      if (labels_[i] == best && (pass == 1 || double(points_[i].t) >= slice))
        hull_in_.push_back({points_[i].x, points_[i].y});
    if (pass == 0 && int(hull_in_.size()) < config_.min_fit_points) continue;
    convexHull(hull_in_, hull_);
    circle = fitCircle(hull_);
  }
  if (!circle) return std::nullopt;
  const auto [x, y, r] = *circle;
  motion_.push(t_us, x, y);
  const auto v = motion_.velocityPxPerMs();
  cx_ = x;
  cy_ = y;
  has_roi_ = true;
  last_ = Detection{t_us, x, y, r, v[0], v[1], best_circ};
  return last_;
}

void AlbericoTracker::dbscan(int box_w, int box_h, double cell_px) {
  // Grid of cells of eps (in pixels) for the neighbour queries.
  const double cell = std::max(1.0, cell_px);
  const int gw = int(std::ceil(double(box_w) / cell)) + 1;
  const int gh = int(std::ceil(double(box_h) / cell)) + 1;
  double x_lo = points_.front().x, y_lo = points_.front().y;
  for (const Point& p : points_) {
    x_lo = std::min(x_lo, double(p.x));
    y_lo = std::min(y_lo, double(p.y));
  }
  cell_head_.assign(std::size_t(gw) * std::size_t(gh), -1);
  next_.assign(points_.size(), -1);
  const auto cellOf = [&](const Point& p) {
    return std::array<int, 2>{int((double(p.x) - x_lo) / cell), int((double(p.y) - y_lo) / cell)};
  };
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const auto c = cellOf(points_[i]);
    const std::size_t ci = std::size_t(c[1]) * std::size_t(gw) + std::size_t(c[0]);
    next_[i] = cell_head_[ci];
    cell_head_[ci] = int(i);
  }
  const double side = double(2 * config_.roi_half_size_px + 1);
  const double eps2 = config_.dbscan_eps * config_.dbscan_eps;
  const double tw = config_.time_weight;
  const auto neighbours = [&](std::size_t i, std::vector<int>& out) {
    out.clear();
    const Point& p = points_[i];
    const auto c = cellOf(p);
    for (int gy = std::max(0, c[1] - 1); gy <= std::min(gh - 1, c[1] + 1); ++gy)
      for (int gx = std::max(0, c[0] - 1); gx <= std::min(gw - 1, c[0] + 1); ++gx)
        for (int j = cell_head_[std::size_t(gy) * std::size_t(gw) + std::size_t(gx)]; j >= 0;
             j = next_[std::size_t(j)]) {
          const Point& q = points_[std::size_t(j)];
          const double dx = double(q.x - p.x) / side, dy = double(q.y - p.y) / side;
          const double dt = tw * double(q.t - p.t);
          if (dx * dx + dy * dy + dt * dt <= eps2) out.push_back(j);
        }
  };
  constexpr int kUnvisited = -2, kNoise = -1;
  labels_.assign(points_.size(), kUnvisited);
  int cluster = 0;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    if (labels_[i] != kUnvisited) continue;
    neighbours(i, members_);
    if (int(members_.size()) < config_.dbscan_min_points) {
      labels_[i] = kNoise;
      continue;
    }
    labels_[i] = cluster;
    stack_.assign(members_.begin(), members_.end());
    while (!stack_.empty()) {
      const auto j = std::size_t(stack_.back());
      stack_.pop_back();
      if (labels_[j] == kNoise) labels_[j] = cluster;  // border point
      if (labels_[j] != kUnvisited) continue;
      labels_[j] = cluster;
      neighbours(j, members_);
      if (int(members_.size()) >= config_.dbscan_min_points)
        stack_.insert(stack_.end(), members_.begin(), members_.end());
    }
    ++cluster;
  }
}

}  // namespace rallies::detect
