#include "rallies/detect/baseline_particle.hpp"

#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::detect {

ParticleFilterTracker::ParticleFilterTracker(SensorGeometry sensor, ParticleFilterConfig config)
    : sensor_(sensor), config_(config), rng_(config.seed), motion_(config.velocity_span_us) {
  if (!sensor.valid()) throw Error("particle filter: invalid sensor size");
  if (config.particles < 1 || config.bins < 1 || config.max_queue_events < 1)
    throw Error("particle filter: particles, bins and queue size must be positive");
  if (!(config.r_min_px > 0 && config.r_max_px >= config.r_min_px))
    throw Error("particle filter: radius range must be positive and increasing");
  particles_.resize(std::size_t(config.particles));
  resampled_.resize(particles_.size());
  queue_.resize(std::size_t(config.max_queue_events));
  bin_scores_.resize(std::size_t(config.bins));
}

int ParticleFilterTracker::eventsPerUpdate() const {
  return std::max(config_.min_events_per_update,
                  int(std::lround(config_.events_per_update_per_r * mr_)));
}

bool ParticleFilterTracker::initialise(std::span<const Event> events, TimeUs t_us,
                                       const Detection* hint) {
  rng_.seed(config_.seed);
  motion_.clear();
  head_ = size_ = 0;
  pending_ = 0;
  started_ = false;
  best_likelihood_ = 0;
  double x = 0, y = 0, r = 0;
  if (hint) {
    x = hint->x_px;
    y = hint->y_px;
    r = hint->r_px;
  } else {
    ErosHoughTracker hough(sensor_, config_.bootstrap);
    if (!hough.initialise(events, t_us, nullptr)) return false;
    const auto c = hough.generate(t_us);
    if (!c) return false;
    x = c->x_px;
    y = c->y_px;
    r = c->r_px;
  }
  r = std::clamp(r, config_.r_min_px, config_.r_max_px);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double s = config_.sigma_px;
  for (Particle& p : particles_)
    p = {x + s * u(rng_), y + s * u(rng_),
         std::clamp(r + 0.2 * s * u(rng_), config_.r_min_px, config_.r_max_px),
         1.0 / double(particles_.size())};
  mx_ = x;
  my_ = y;
  mr_ = r;
  started_ = true;
  newest_us_ = t_us;
  for (const Event& e : events) {
    const double h = mr_ + config_.roi_margin_px;
    if (std::abs(double(e.x) - mx_) > h || std::abs(double(e.y) - my_) > h) continue;
    queue_[head_] = e;
    head_ = (head_ + 1) % queue_.size();
    if (size_ < queue_.size()) ++size_;
  }
  update(t_us);
  if (best_likelihood_ <= config_.truethresh * config_.bins) {
    started_ = false;
    return false;
  }
  return true;
}

void ParticleFilterTracker::take(const Event& e) {
  newest_us_ = e.t_us;
  const double h = mr_ + config_.roi_margin_px;
  if (std::abs(double(e.x) - mx_) > h || std::abs(double(e.y) - my_) > h) return;
  queue_[head_] = e;
  head_ = (head_ + 1) % queue_.size();
  if (size_ < queue_.size()) ++size_;
  if (++pending_ >= eventsPerUpdate()) update(e.t_us);
}

void ParticleFilterTracker::accept(std::span<const Event> events) {
  if (!started_) return;
  for (const Event& e : events) take(e);
}

double ParticleFilterTracker::likelihood(double x_px, double y_px, double r_px) const {
  std::fill(bin_scores_.begin(), bin_scores_.end(), 0.0f);
  const double bins = double(config_.bins);
  const double outer = 1.0 + config_.inlier_px;
  const double neg = config_.negbias * bins / (kPi * r_px * r_px);
  const double to_bin = bins / (2.0 * kPi);
  const std::size_t cap = queue_.size();
  double sum = 0, best = 0;
  for (std::size_t i = 0; i < size_; ++i) {
    const Event& e = queue_[(head_ + cap - 1 - i) % cap];
    if (newest_us_ - e.t_us > config_.max_queue_age_us) break;
    const double dx = double(e.x) - x_px, dy = double(e.y) - y_px;
    const double d = std::sqrt(dx * dx + dy * dy) - r_px;
    const double ad = std::abs(d);
    if (ad < outer) {
      const double s = ad < 1.0 ? 1.0 : 1.0 - (ad - 1.0) / config_.inlier_px;
      auto b = int((std::atan2(dy, dx) + kPi) * to_bin);
      b = std::clamp(b, 0, config_.bins - 1);
      float& slot = bin_scores_[std::size_t(b)];
      if (float(s) > slot) {
        sum += s - double(slot);
        slot = float(s);
      }
    } else if (d < -outer) {
      sum -= neg;
    }
    best = std::max(best, sum);
  }
  return best;
}

void ParticleFilterTracker::update(TimeUs t_us) {
  pending_ = 0;
  const double s = config_.sigma_px;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double total = 0;
  best_likelihood_ = 0;
  for (Particle& p : particles_) {
    p.x += s * u(rng_);
    p.y += s * u(rng_);
    p.r = std::clamp(p.r + 0.2 * s * u(rng_), config_.r_min_px, config_.r_max_px);
    const double l = likelihood(p.x, p.y, p.r);
    best_likelihood_ = std::max(best_likelihood_, l);
    p.w *= std::max(l, 1e-6);
    total += p.w;
  }
  const double n = double(particles_.size());
  if (!(total > 0)) {
    for (Particle& p : particles_) p.w = 1.0 / n;
  } else {
    for (Particle& p : particles_) p.w /= total;
  }
  mx_ = my_ = mr_ = 0;
  double sum_w2 = 0;
  for (const Particle& p : particles_) {
    mx_ += p.w * p.x;
    my_ += p.w * p.y;
    mr_ += p.w * p.r;
    sum_w2 += p.w * p.w;
  }
  if (best_likelihood_ > config_.truethresh * config_.bins) motion_.push(t_us, mx_, my_);
  const double ess = 1.0 / sum_w2;
  if (config_.resample_every_step || ess < 0.5 * n) {
    // Roulette: each new particle picks an old one with probability its weight.
    std::uniform_real_distribution<double> pick(0.0, 1.0);
    for (Particle& q : resampled_) {
      double target = pick(rng_), acc = 0;
      std::size_t k = 0;
      for (; k + 1 < particles_.size(); ++k) {
        acc += particles_[k].w;
        if (acc >= target) break;
      }
      q = particles_[k];
      q.w = 1.0 / n;
    }
    particles_.swap(resampled_);
  }
}

std::optional<Detection> ParticleFilterTracker::generate(TimeUs t_us) {
  if (!started_) return std::nullopt;
  if (pending_ > 0) update(t_us);
  const double thresh = config_.truethresh * config_.bins;
  if (best_likelihood_ <= thresh) return std::nullopt;
  const auto v = motion_.velocityPxPerMs();
  return Detection{
      t_us, mx_, my_, mr_, v[0], v[1], std::min(1.0, best_likelihood_ / double(config_.bins))};
}

}  // namespace rallies::detect
