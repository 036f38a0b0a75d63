#pragma once
// The particle filter baseline (Glover and Bartolozzi, iCub event-driven tracking): particles
// (x, y, r) scored by a circle-ring likelihood of the newest events of a region of interest,
// with an adaptive event window. See docs/baselines.md.
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include "rallies/detect/baseline.hpp"
#include "rallies/detect/baseline_eros_hough.hpp"

namespace rallies::detect {

struct ParticleFilterConfig {
  int particles = 32;     ///< number of particles
  double sigma_px = 2.0;  ///< prediction: uniform noise +-sigma on x, y, +-0.2 sigma on r
  double r_min_px = 3.0;  ///< radius range of the particles
  double r_max_px = 24.0;
  int bins = 64;               ///< angular bins of the ring likelihood
  double inlier_px = 1.0;      ///< score 1 for |d| < 1 px, falling to 0 at 1 + inlier px
  double negbias = 3.0;        ///< an event inside the circle subtracts negbias * bins / (pi r^2)
  double truethresh = 0.4;     ///< tracking when the best likelihood exceeds truethresh * bins
  int roi_margin_px = 10;      ///< events are queued inside a square of half-size r + margin
  int max_queue_events = 128;  ///< the newest-first event queue holds at most this many events
  TimeUs max_queue_age_us = 20000;       ///< and none older than this (relative to the newest)
  double events_per_update_per_r = kPi;  ///< an update every (this * r) new events in the RoI
  int min_events_per_update = 8;         ///< and at least this many
  bool resample_every_step = true;  ///< roulette resampling every update (else when ESS < N / 2)
  std::uint64_t seed = 1;           ///< random generator seed (std::mt19937_64)
  TimeUs velocity_span_us = 3000;   ///< positions used for the velocity estimate
  /// Initialisation without a hint: the Hough detector of Ziegler et al. over the full sensor.
  ErosHoughConfig bootstrap;
};

class ParticleFilterTracker final : public BaselineTracker {
 public:
  ParticleFilterTracker(SensorGeometry sensor, ParticleFilterConfig config = {});
  [[nodiscard]] const char* name() const override { return "particle"; }
  /// Particles start around the hint or, with none, the full-sensor Hough circle of `events`
  /// (spread +-sigma); the events then update them. False when there is no starting circle or
  /// the filter is not tracking after the update.
  bool initialise(std::span<const Event> events, TimeUs t_us, const Detection* hint) override;
  void accept(std::span<const Event> events) override;
  /// Updates with the pending events, then the weighted mean when tracking, none otherwise.
  std::optional<Detection> generate(TimeUs t_us) override;

  /// The ring likelihood of a circle for the queued events (best over newest-first prefixes).
  [[nodiscard]] double likelihood(double x_px, double y_px, double r_px) const;
  [[nodiscard]] double bestLikelihood() const { return best_likelihood_; }

 private:
  struct Particle {
    double x, y, r, w;
  };
  void take(const Event& e);
  void update(TimeUs t_us);
  [[nodiscard]] int eventsPerUpdate() const;
  SensorGeometry sensor_;
  ParticleFilterConfig config_;
  std::mt19937_64 rng_;
  MotionHistory motion_;
  std::vector<Particle> particles_, resampled_;
  std::vector<Event> queue_;  ///< ring buffer, newest at head_ - 1
  std::size_t head_ = 0, size_ = 0;
  int pending_ = 0;
  bool started_ = false;
  double mx_ = 0, my_ = 0, mr_ = 0;  ///< weighted mean
  double best_likelihood_ = 0;
  TimeUs newest_us_ = 0;
  mutable std::vector<float> bin_scores_;
};

}  // namespace rallies::detect
