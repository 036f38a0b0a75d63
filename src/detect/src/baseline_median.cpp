#include "rallies/detect/baseline_median.hpp"

#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::detect {
namespace {

double medianOf(std::vector<double>& v) {
  const std::size_t n = v.size(), mid = n / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(mid), v.end());
  const double hi = v[mid];
  if (n % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(mid));
  return 0.5 * (lo + hi);
}

}  // namespace

MedianFilterTracker::MedianFilterTracker(SensorGeometry sensor, MedianFilterConfig config)
    : sensor_(sensor), config_(config), motion_(config.velocity_span_us) {
  if (!sensor.valid()) throw Error("median filter: invalid sensor size");
  if (config.max_events < 1 || config.min_events < 1 || config.update_every_events < 1)
    throw Error("median filter: event counts must be positive");
  ring_.resize(std::size_t(config.max_events));
  xs_.reserve(ring_.size());
  ys_.reserve(ring_.size());
  ds_.reserve(ring_.size());
}

bool MedianFilterTracker::initialise(std::span<const Event> events, TimeUs t_us,
                                     const Detection* hint) {
  head_ = size_ = 0;
  since_update_ = 0;
  motion_.clear();
  started_ = false;
  if (hint) {
    cx_ = hint->x_px;
    cy_ = hint->y_px;
    r_ = hint->r_px;
  } else {
    ErosHoughTracker hough(sensor_, config_.bootstrap);
    if (!hough.initialise(events, t_us, nullptr)) return false;
    const auto c = hough.generate(t_us);
    if (!c) return false;
    cx_ = c->x_px;
    cy_ = c->y_px;
    r_ = c->r_px;
  }
  started_ = true;
  for (const Event& e : events) take(e);
  if (!update(t_us)) {
    started_ = false;
    return false;
  }
  return true;
}

void MedianFilterTracker::take(const Event& e) {
  const double h = config_.roi_half_size_px;
  if (std::abs(double(e.x) - cx_) > h || std::abs(double(e.y) - cy_) > h) return;
  ring_[head_] = e;
  head_ = (head_ + 1) % ring_.size();
  if (size_ < ring_.size()) ++size_;
  if (++since_update_ >= config_.update_every_events) update(e.t_us);
}

void MedianFilterTracker::accept(std::span<const Event> events) {
  if (!started_) return;
  for (const Event& e : events) take(e);
}

bool MedianFilterTracker::update(TimeUs t_us) {
  since_update_ = 0;
  xs_.clear();
  ys_.clear();
  const std::size_t cap = ring_.size();
  for (std::size_t i = 0; i < size_; ++i) {
    const Event& e = ring_[(head_ + cap - 1 - i) % cap];
    if (e.t_us > t_us) continue;
    if (t_us - e.t_us >= config_.window_us) break;
    xs_.push_back(e.x);
    ys_.push_back(e.y);
  }
  if (int(xs_.size()) < config_.min_events) return false;
  const double mx = medianOf(xs_);
  const double my = medianOf(ys_);
  // xs_ and ys_ are now permuted independently: walk the ring again for the radius.
  ds_.clear();
  for (std::size_t i = 0; i < size_; ++i) {
    const Event& e = ring_[(head_ + cap - 1 - i) % cap];
    if (e.t_us > t_us) continue;
    if (t_us - e.t_us >= config_.window_us) break;
    ds_.push_back(std::hypot(double(e.x) - mx, double(e.y) - my));
  }
  cx_ = mx;
  cy_ = my;
  r_ = medianOf(ds_);
  motion_.push(t_us, mx, my);
  return true;
}

std::optional<Detection> MedianFilterTracker::generate(TimeUs t_us) {
  if (!started_ || !update(t_us)) return std::nullopt;
  const auto v = motion_.velocityPxPerMs();
  // Confidence: the share of the window's capacity filled (the original has none).
  const double conf = std::min(1.0, double(xs_.size()) / double(ring_.size()));
  return Detection{t_us, cx_, cy_, r_, v[0], v[1], conf};
}

}  // namespace rallies::detect
