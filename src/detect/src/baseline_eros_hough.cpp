#include "rallies/detect/baseline_eros_hough.hpp"

#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::detect {

ErosSurface::ErosSurface(SensorGeometry sensor, int k, double alpha)
    : sensor_(sensor), half_(k / 2), decay_(float(std::pow(alpha, 1.0 / double(k)))) {
  if (!sensor.valid()) throw Error("EROS surface: invalid sensor size");
  if (k < 1 || k % 2 == 0) throw Error("EROS surface: k must be odd and positive");
  if (!(alpha > 0 && alpha < 1)) throw Error("EROS surface: alpha must be in (0, 1)");
  values_.assign(std::size_t(sensor.width_px) * std::size_t(sensor.height_px), 0);
}

void ErosSurface::update(const Event& e) {
  const int x = int(e.x), y = int(e.y);
  if (!sensor_.contains(x, y)) return;
  const int xa = std::max(0, x - half_), xb = std::min(sensor_.width_px - 1, x + half_);
  const int ya = std::max(0, y - half_), yb = std::min(sensor_.height_px - 1, y + half_);
  const auto w = std::size_t(sensor_.width_px);
  for (int yy = ya; yy <= yb; ++yy) {
    std::uint8_t* row = values_.data() + std::size_t(yy) * w;
    for (int xx = xa; xx <= xb; ++xx) row[xx] = std::uint8_t(float(row[xx]) * decay_);
  }
  values_[std::size_t(y) * w + std::size_t(x)] = 255;
}

void ErosSurface::clear() {
  std::fill(values_.begin(), values_.end(), std::uint8_t{0});
}

HoughCircleDetector::HoughCircleDetector(HoughCircleConfig config) : config_(config) {
  if (!(config.r_min_px > 0 && config.r_max_px >= config.r_min_px && config.r_step_px > 0))
    throw Error("Hough circle detector: radius range must be positive and increasing");
  for (double r = config.r_min_px; r <= config.r_max_px + 1e-9; r += config.r_step_px) {
    radii_.push_back(r);
    // Points of the circle, two per pixel of circumference, rounded and deduplicated.
    const int n = std::max(8, int(std::ceil(4.0 * kPi * r)));
    std::vector<std::array<int, 2>> pts;
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * kPi * double(i) / double(n);
      pts.push_back({int(std::lround(r * std::cos(a))), int(std::lround(r * std::sin(a)))});
    }
    std::sort(pts.begin(), pts.end());
    pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
    offsets_.push_back(std::move(pts));
  }
}

std::optional<HoughCircle> HoughCircleDetector::detect(const ErosSurface& surface, int x0, int y0,
                                                       int x1, int y1) {
  const SensorGeometry& s = surface.sensor();
  x0 = std::max(0, x0);
  y0 = std::max(0, y0);
  x1 = std::min(s.width_px, x1);
  y1 = std::min(s.height_px, y1);
  const int bw = x1 - x0, bh = y1 - y0;
  if (bw <= 0 || bh <= 0) return std::nullopt;

  // Active pixels and their integral image (for the local share of active pixels).
  active_.clear();
  const auto iw = std::size_t(bw + 1);
  integral_.assign(iw * std::size_t(bh + 1), 0);
  for (int y = 0; y < bh; ++y) {
    std::int32_t row = 0;
    for (int x = 0; x < bw; ++x) {
      const bool a = int(surface.at(x0 + x, y0 + y)) >= config_.active_threshold;
      if (a) active_.push_back({x, y});
      row += a ? 1 : 0;
      integral_[std::size_t(y + 1) * iw + std::size_t(x + 1)] =
          integral_[std::size_t(y) * iw + std::size_t(x + 1)] + row;
    }
  }
  if (active_.empty()) return std::nullopt;
  const auto boxCount = [&](int xa, int ya, int xb, int yb) {  // [xa, xb) x [ya, yb), clipped
    xa = std::clamp(xa, 0, bw);
    xb = std::clamp(xb, 0, bw);
    ya = std::clamp(ya, 0, bh);
    yb = std::clamp(yb, 0, bh);
    if (xb <= xa || yb <= ya) return std::pair<double, double>{0.0, 0.0};
    const auto at = [&](int x, int y) { return integral_[std::size_t(y) * iw + std::size_t(x)]; };
    return std::pair<double, double>{double(at(xb, yb) - at(xa, yb) - at(xb, ya) + at(xa, ya)),
                                     double(xb - xa) * double(yb - ya)};
  };

  acc_.resize(std::size_t(bw) * std::size_t(bh));
  std::optional<HoughCircle> best;
  for (std::size_t ri = 0; ri < radii_.size(); ++ri) {
    std::fill(acc_.begin(), acc_.end(), std::uint16_t{0});
    const auto& offs = offsets_[ri];
    for (const auto& p : active_)
      for (const auto& o : offs) {
        const int cx = p[0] - o[0], cy = p[1] - o[1];
        if (cx < 0 || cy < 0 || cx >= bw || cy >= bh) continue;
        ++acc_[std::size_t(cy) * std::size_t(bw) + std::size_t(cx)];
      }
    const auto it = std::max_element(acc_.begin(), acc_.end());
    const auto idx = std::size_t(it - acc_.begin());
    const double support = double(*it) / double(offs.size());
    if (support < config_.min_support) continue;
    const int mx = int(idx % std::size_t(bw)), my = int(idx / std::size_t(bw));
    const double r = radii_[ri];
    const int h = int(std::ceil(2.0 * r));
    const auto [count, area] = boxCount(mx - h, my - h, mx + h + 1, my + h + 1);
    const double rho = area > 0 ? count / area : 0.0;
    const double contrast = support - rho;
    const double sd = std::sqrt(rho * (1.0 - rho) / double(offs.size()));
    if (contrast < config_.min_contrast || contrast < config_.min_z * sd ||
        (best && contrast <= best->contrast))
      continue;
    // Sub-pixel centre: vote-weighted mean over the 3 x 3 cells around the peak.
    double sw = 0, sx = 0, sy = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int cx = mx + dx, cy = my + dy;
        if (cx < 0 || cy < 0 || cx >= bw || cy >= bh) continue;
        const double v = acc_[std::size_t(cy) * std::size_t(bw) + std::size_t(cx)];
        sw += v;
        sx += v * cx;
        sy += v * cy;
      }
    best = HoughCircle{x0 + sx / sw, y0 + sy / sw, r, support, contrast};
  }
  return best;
}

ErosHoughTracker::ErosHoughTracker(SensorGeometry sensor, ErosHoughConfig config)
    : sensor_(sensor),
      config_(config),
      surface_(sensor, config.eros_k, config.eros_alpha),
      hough_(config.hough),
      motion_(config.velocity_span_us) {}

bool ErosHoughTracker::initialise(std::span<const Event> events, TimeUs t_us,
                                  const Detection* hint) {
  surface_.clear();
  surface_.update(events);
  motion_.clear();
  last_.reset();
  last_event_us_ = events.empty() ? t_us : events.back().t_us;
  started_ = false;
  std::optional<HoughCircle> c;
  if (hint) {
    const int h = config_.roi_half_size_px;
    const int hx = int(std::lround(hint->x_px)), hy = int(std::lround(hint->y_px));
    c = hough_.detect(surface_, hx - h, hy - h, hx + h + 1, hy + h + 1);
  } else {
    c = hough_.detect(surface_, 0, 0, sensor_.width_px, sensor_.height_px);
  }
  last_detect_us_ = t_us;
  if (!c) return false;
  started_ = true;
  cx_ = c->x_px;
  cy_ = c->y_px;
  motion_.push(t_us, c->x_px, c->y_px);
  last_ = Detection{t_us, c->x_px, c->y_px, c->r_px, 0, 0, std::min(1.0, c->support)};
  return true;
}

void ErosHoughTracker::accept(std::span<const Event> events) {
  for (const Event& e : events) {
    surface_.update(e);
    last_event_us_ = e.t_us;
    if (started_ && e.t_us - last_detect_us_ >= config_.detect_period_us) detectInRoi(e.t_us);
  }
}

std::optional<Detection> ErosHoughTracker::generate(TimeUs t_us) {
  if (!started_) return std::nullopt;
  return detectInRoi(t_us);
}

std::optional<Detection> ErosHoughTracker::detectInRoi(TimeUs t_us) {
  last_detect_us_ = t_us;
  const int h = config_.roi_half_size_px;
  const int x = int(std::lround(cx_)), y = int(std::lround(cy_));
  const auto c = hough_.detect(surface_, x - h, y - h, x + h + 1, y + h + 1);
  if (!c) return std::nullopt;
  cx_ = c->x_px;
  cy_ = c->y_px;
  motion_.push(t_us, c->x_px, c->y_px);
  const auto v = motion_.velocityPxPerMs();
  last_ = Detection{t_us, c->x_px, c->y_px, c->r_px, v[0], v[1], std::min(1.0, c->support)};
  return last_;
}

}  // namespace rallies::detect
