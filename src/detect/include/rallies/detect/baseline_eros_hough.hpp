#pragma once
// Ziegler et al. 2025: an event-by-event EROS surface and a Hough circle detector inside a
// region of interest that follows the ball, bootstrapped by a detection over the full sensor.
// The Hough detector (on the EROS surface thresholded) also bootstraps the median filter and the
// particle filter when they get no position hint. See docs/baselines.md.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "rallies/detect/baseline.hpp"

namespace rallies::detect {

/// Exponential reduced ordinal surface: per event, the k x k neighbourhood (clipped to the
/// sensor) is multiplied by d = alpha^(1/k), then the event's pixel is set to 255.
class ErosSurface {
 public:
  ErosSurface(SensorGeometry sensor, int k = 7, double alpha = 0.3);
  /// Applies one event (an event outside the sensor is ignored).
  void update(const Event& e);
  void update(std::span<const Event> events) {
    for (const Event& e : events) update(e);
  }
  /// All pixels to 0.
  void clear();
  [[nodiscard]] std::uint8_t at(int x, int y) const {
    return values_[std::size_t(y) * std::size_t(sensor_.width_px) + std::size_t(x)];
  }
  [[nodiscard]] const SensorGeometry& sensor() const { return sensor_; }

 private:
  SensorGeometry sensor_;
  int half_;
  float decay_;
  std::vector<std::uint8_t> values_;
};

struct HoughCircleConfig {
  double r_min_px = 3.0;   ///< smallest radius searched
  double r_max_px = 24.0;  ///< largest radius searched
  double r_step_px = 1.0;  ///< radius step
  /// EROS pixels at or above this value vote (255 alpha: newer than about k events around it).
  int active_threshold = 76;
  /// Share of a circle's points with an active pixel needed (votes / points of the circle; the
  /// vote threshold proportional to 1 / (2 pi r)).
  double min_support = 0.3;
  /// Support minus the share of active pixels in the square of half-size 2 r around the centre
  /// needed: a circle must stand out of its surroundings (dense clutter supports every circle).
  double min_contrast = 0.2;
  /// And the contrast must be this many binomial standard deviations sqrt(rho (1 - rho) / n) of
  /// the local share rho over the circle's n points: a small circle in clutter is often
  /// supported by chance.
  double min_z = 5.0;
};

/// A circle found by the Hough detector.
struct HoughCircle {
  double x_px = 0, y_px = 0, r_px = 0;
  double support = 0;   ///< votes / circle points (may exceed 1 for a thick edge)
  double contrast = 0;  ///< support minus the local share of active pixels
};

/// Hough circle voting on the active pixels of an EROS surface inside a box: each active pixel
/// votes for the centres at distance r, one accumulator per radius (reused between calls).
class HoughCircleDetector {
 public:
  explicit HoughCircleDetector(HoughCircleConfig config = {});
  /// The best circle (highest contrast) with centre in [x0, x1) x [y0, y1) (clipped to the
  /// sensor), voting from the active pixels of that box; none when no circle passes the support
  /// and contrast thresholds.
  std::optional<HoughCircle> detect(const ErosSurface& surface, int x0, int y0, int x1, int y1);
  [[nodiscard]] const HoughCircleConfig& config() const { return config_; }

 private:
  HoughCircleConfig config_;
  std::vector<double> radii_;
  std::vector<std::vector<std::array<int, 2>>> offsets_;  ///< per radius, unique pixel offsets
  std::vector<std::uint16_t> acc_;
  std::vector<std::int32_t> integral_;
  std::vector<std::array<int, 2>> active_;
};

struct ErosHoughConfig {
  int eros_k = 7;             ///< EROS neighbourhood size (pixels, odd)
  double eros_alpha = 0.3;    ///< EROS decay: the neighbourhood is multiplied by alpha^(1/k)
  HoughCircleConfig hough;    ///< circle detector
  int roi_half_size_px = 40;  ///< the region of interest: a square of this half-size
  /// The detector runs inside accept whenever this much event time passed since its last run
  /// (the original runs it as often as it can in a second thread), and at every generate.
  TimeUs detect_period_us = 1000;
  TimeUs velocity_span_us = 3000;  ///< positions used for the velocity estimate
};

class ErosHoughTracker final : public BaselineTracker {
 public:
  ErosHoughTracker(SensorGeometry sensor, ErosHoughConfig config = {});
  [[nodiscard]] const char* name() const override { return "eros-hough"; }
  /// Clears the surface, applies `events`; then detects inside the RoI around the hint or, with
  /// no hint, over the full sensor. False when no circle is found.
  bool initialise(std::span<const Event> events, TimeUs t_us, const Detection* hint) override;
  void accept(std::span<const Event> events) override;
  /// Runs the detector in the RoI at t: the circle found (the RoI moves to it), or none (the RoI
  /// stays).
  std::optional<Detection> generate(TimeUs t_us) override;

 private:
  std::optional<Detection> detectInRoi(TimeUs t_us);
  SensorGeometry sensor_;
  ErosHoughConfig config_;
  ErosSurface surface_;
  HoughCircleDetector hough_;
  MotionHistory motion_;
  bool started_ = false;
  double cx_ = 0, cy_ = 0;
  TimeUs last_event_us_ = 0;
  TimeUs last_detect_us_ = 0;
  std::optional<Detection> last_;
};

}  // namespace rallies::detect
