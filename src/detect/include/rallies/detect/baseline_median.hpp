#pragma once
// The median filter baseline (Ziegler et al. 2025): the ball is the median of the coordinates of
// the recent events inside a square region of interest, which follows it. See docs/baselines.md.
#include <optional>
#include <span>
#include <vector>

#include "rallies/detect/baseline.hpp"
#include "rallies/detect/baseline_eros_hough.hpp"

namespace rallies::detect {

struct MedianFilterConfig {
  int roi_half_size_px = 30;       ///< the region of interest: a square of this half-size
  TimeUs window_us = 1000;         ///< events of the RoI at most this old make the median
  int max_events = 256;            ///< and at most this many (the newest)
  int min_events = 12;             ///< fewer events in the window: the ball is lost (no output)
  int update_every_events = 16;    ///< the RoI moves to the median after this many new events
  TimeUs velocity_span_us = 5000;  ///< positions used for the velocity estimate
  /// Initialisation without a hint: the Hough detector of Ziegler et al. over the full sensor.
  ErosHoughConfig bootstrap;
};

class MedianFilterTracker final : public BaselineTracker {
 public:
  MedianFilterTracker(SensorGeometry sensor, MedianFilterConfig config = {});
  [[nodiscard]] const char* name() const override { return "median"; }
  /// The RoI starts at the hint or, with none, at the full-sensor Hough circle of `events`;
  /// false when there is no such circle or the RoI then holds fewer than min_events events.
  bool initialise(std::span<const Event> events, TimeUs t_us, const Detection* hint) override;
  void accept(std::span<const Event> events) override;
  /// The median of the RoI's events of (t - window, t]; radius = the median distance of those
  /// events to it (the original gives no radius).
  std::optional<Detection> generate(TimeUs t_us) override;

 private:
  void take(const Event& e);
  bool update(TimeUs t_us);  ///< median of the window ending at t_us; false if too few events
  SensorGeometry sensor_;
  MedianFilterConfig config_;
  MotionHistory motion_;
  std::vector<Event> ring_;  ///< RoI events, ring buffer of max_events
  std::size_t head_ = 0, size_ = 0;
  int since_update_ = 0;
  bool started_ = false;
  double cx_ = 0, cy_ = 0, r_ = 0;
  std::vector<double> xs_, ys_, ds_;  ///< scratch
};

}  // namespace rallies::detect
