#pragma once
// The per-pixel event-camera model (ESIM / v2e family), driven by a renderer.
//
// Each pixel follows the log intensity L = ln(eps + I) of the linear intensity I it is given,
// through an optional first-order low-pass (the photoreceptor). It keeps a reference level L_ref;
// whenever the filtered level moves a contrast threshold (C+ up, C- down, per pixel) away from
// L_ref, it emits an event of that polarity and L_ref moves by the threshold. Events closer than
// the refractory period to the pixel's previous emitted event are dropped (L_ref still moves, as
// in ESIM). Shot-noise, leak and hot-pixel events are added over whole intervals. The equations,
// defaults and approximations are in docs/simulation.md ("Event pixel model").
//
// Intensities are linear, in arbitrary units (nominally [0, 1] for a well-exposed scene, to which
// log_eps refers); negative values count as 0.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/core/types.hpp"

namespace rallies::config {
class Node;
}

namespace rallies::sim {

/// Parameters of the pixel model. Defaults are those of an EVK4-like sensor in good light.
struct EventSensorConfig {
  double contrast_on = 0.25;         ///< C+, nominal ON threshold (log units)
  double contrast_off = 0.25;        ///< C-, nominal OFF threshold (log units)
  double threshold_mismatch = 0.03;  ///< sigma of the per-pixel Gaussian threshold mismatch
  double min_contrast = 0.01;        ///< per-pixel thresholds are clamped to at least this
  TimeUs refractory_us = 100;        ///< events closer than this to the previous one are dropped
  double cutoff_hz = 400.0;          ///< photoreceptor low-pass cut-off; 0 = no low-pass
  /// Linear intensity at and above which the cut-off is cutoff_hz; below it the cut-off scales
  /// with (I + log_eps) / cutoff_full_intensity (dim pixels lag, as in v2e). 0 = constant cut-off.
  double cutoff_full_intensity = 0.0;
  double shot_noise_rate_hz = 0.2;   ///< per pixel, random polarity
  double leak_rate_hz = 0.05;        ///< per pixel, ON events (drift of the reference level)
  double hot_pixel_fraction = 1e-5;  ///< share of pixels that are hot
  double hot_pixel_rate_hz = 100.0;  ///< event rate of each hot pixel, random polarity
  double log_eps = 1e-3;             ///< eps in L = ln(eps + I)
};

/// Throws Error naming the first field out of its range (the ranges of parseEventSensorConfig).
void validate(const EventSensorConfig& config);

/// Reads a mapping with the keys of EventSensorConfig (all optional, defaults as above); unknown
/// keys and values out of range are errors that name the file, line and key.
EventSensorConfig parseEventSensorConfig(const config::Node& node);
/// Same, from YAML text; `source` names it in errors.
EventSensorConfig parseEventSensorConfig(const std::string& yaml_text, const std::string& source);

/// Ranges for domain randomisation; see randomise. [lo, hi] pairs; "log" ranges are drawn
/// log-uniformly, the others uniformly.
struct EventSensorRanges {
  double contrast_lo = 0.1, contrast_hi = 0.35;       ///< C+ (uniform)
  double contrast_ratio_lo = 0.75;                    ///< C- = C+ * ratio, ratio log-uniform in
  double contrast_ratio_hi = 1.0 / 0.75;              ///< [lo, hi]
  double mismatch_lo = 0.001, mismatch_hi = 0.05;     ///< uniform
  double cutoff_lo_hz = 100.0, cutoff_hi_hz = 900.0;  ///< uniform
  double shot_lo_hz = 0.02, shot_hi_hz = 1.0;         ///< log
  double leak_lo_hz = 0.01, leak_hi_hz = 0.5;         ///< log
  double refractory_lo_us = 10.0, refractory_hi_us = 1000.0;  ///< log
  double hot_fraction_lo = 0.0, hot_fraction_hi = 1e-4;       ///< uniform
  double hot_rate_lo_hz = 10.0, hot_rate_hi_hz = 1000.0;      ///< log
};

/// Reads ranges from a mapping whose keys each take a [low, high] pair: contrast, contrast_ratio,
/// mismatch, cutoff_hz, shot_noise_hz, leak_hz, refractory_us, hot_pixel_fraction,
/// hot_pixel_rate_hz. Keys left out keep `base`'s range. Unknown keys, pairs with low > high,
/// values outside the pixel model's ranges (parseEventSensorConfig) and non-positive ends of the
/// log-uniform ranges are errors naming the file, line and key.
EventSensorRanges parseEventSensorRanges(const config::Node& node, EventSensorRanges base = {});
/// Same, from YAML text; `source` names it in errors.
EventSensorRanges parseEventSensorRanges(const std::string& yaml_text, const std::string& source,
                                         EventSensorRanges base = {});

/// A copy of `base` with thresholds, mismatch, cut-off, noise rates, refractory period and hot
/// pixels drawn from `ranges` (log_eps, min_contrast and cutoff_full_intensity are kept).
EventSensorConfig randomise(const EventSensorConfig& base, std::mt19937_64& rng,
                            const EventSensorRanges& ranges = {});

/// What a sensor has produced since construction.
struct EventSensorStats {
  std::uint64_t signal_on = 0;           ///< ON events from intensity changes
  std::uint64_t signal_off = 0;          ///< OFF events from intensity changes
  std::uint64_t dropped_refractory = 0;  ///< crossings dropped inside the refractory period
  std::uint64_t noise_shot = 0;
  std::uint64_t noise_leak = 0;
  std::uint64_t noise_hot = 0;

  [[nodiscard]] std::uint64_t signal() const { return signal_on + signal_off; }
  [[nodiscard]] std::uint64_t noise() const { return noise_shot + noise_leak + noise_hot; }
  [[nodiscard]] std::uint64_t emitted() const { return signal() + noise(); }
};

/// A width x height array of event pixels. Deterministic in (config, seed, sequence of calls).
///
/// Watermark contract: events are kept internally until drain(up_to) hands over, sorted by
/// (t, y, x, p), those with t < up_to. The caller must not drain past a time before which later
/// calls could still produce events: update(..., t) produces events in [t_prev, t] where t_prev is
/// each pixel's previous update time, addNoise(t0, t1) produces events in [t0, t1). So drain up to
/// at most the oldest previous-update time of any pixel that will be updated later, and at most
/// the t0 of any later addNoise; an event that breaks the contract is still handed over by the
/// next drain but out of order with what was already drained.
class EventSensor {
 public:
  /// Thresholds (with mismatch) and hot pixels are drawn here from `seed`; the noise stream of
  /// addNoise is seeded from it too. Throws Error on a bad config, std::invalid_argument on a bad
  /// size. Every pixel must be set by reset() before update().
  EventSensor(int width_px, int height_px, const EventSensorConfig& config, std::uint64_t seed);

  /// Every pixel takes `linear_intensity` (width*height, row-major) at `t_us` as its settled state:
  /// reference, filtered and input levels all equal ln(eps + I); no events. Pending events and the
  /// statistics are kept.
  void reset(const float* linear_intensity, TimeUs t_us);

  /// Pixels x0 <= x < x0 + w, y0 <= y < y0 + h take `linear_intensity` (w*h, row-major, rows
  /// `row_stride` floats apart; 0 = w) at `t_us`, which must not be before the previous update of
  /// any of them. The input is taken as linear in time in log intensity between each pixel's two
  /// samples; the low-pass is integrated exactly for it; crossings get times interpolated linearly
  /// between the two samples, rounded to 1 us. A pixel whose input did not change and whose
  /// filter has settled costs a comparison. Pixels outside the region keep their state at no cost.
  /// Throws std::logic_error before reset(), std::invalid_argument for a region outside the sensor
  /// or a time before a pixel's previous update (the pixels before it in the region are updated).
  void update(int x0, int y0, int w, int h, const float* linear_intensity, TimeUs t_us,
              int row_stride = 0);

  /// Shot-noise, leak and hot-pixel events with times in [t0_us, t1_us) over the whole array:
  /// Poisson counts over the array, then uniform pixels and times. Noise events neither move the
  /// reference level nor obey or restart the refractory period.
  void addNoise(TimeUs t0_us, TimeUs t1_us);

  /// Appends to `out`, sorted by (t, y, x, p), the pending events with t < up_to_us; keeps the
  /// others. See the watermark contract above.
  void drain(TimeUs up_to_us, std::vector<Event>& out);

  [[nodiscard]] std::size_t pendingCount() const { return pending_.size(); }
  [[nodiscard]] const EventSensorStats& eventCount() const { return stats_; }

  [[nodiscard]] int width_px() const { return width_; }
  [[nodiscard]] int height_px() const { return height_; }
  [[nodiscard]] SensorGeometry geometry() const { return {width_, height_}; }
  [[nodiscard]] const EventSensorConfig& config() const { return config_; }

  /// Per-pixel state, for inspection.
  [[nodiscard]] float thresholdOn(int x, int y) const { return thr_on_[index(x, y)]; }
  [[nodiscard]] float thresholdOff(int x, int y) const { return thr_off_[index(x, y)]; }
  [[nodiscard]] bool isHot(int x, int y) const { return hot_flag_[index(x, y)] != 0; }
  [[nodiscard]] const std::vector<std::uint32_t>& hotPixels() const { return hot_pixels_; }
  [[nodiscard]] float referenceLevel(int x, int y) const { return ref_[index(x, y)]; }
  [[nodiscard]] double filteredLevel(int x, int y) const { return filt_[index(x, y)]; }
  [[nodiscard]] TimeUs lastUpdate(int x, int y) const { return t_update_[index(x, y)]; }

 private:
  [[nodiscard]] std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(x);
  }
  void updatePixel(std::size_t i, int x, int y, float intensity, TimeUs t_us);
  void pushNoise(std::uint32_t pixel, TimeUs t_us, std::int16_t p);

  int width_ = 0, height_ = 0;
  EventSensorConfig config_;
  bool initialised_ = false;

  // Hot per-pixel state (touched for every updated pixel).
  std::vector<float> in_lin_;     // last linear input
  std::vector<float> in_log_;     // ln(eps + last input)
  std::vector<double> filt_;      // low-passed log level at the last update (double: a float
                                  // would stall a slow filter short of its input)
  std::vector<TimeUs> t_update_;  // time of the last update
  // Per-pixel state touched only when the pixel moves.
  std::vector<float> ref_;       // reference level
  std::vector<TimeUs> t_event_;  // time of the last emitted event
  std::vector<float> thr_on_, thr_off_;
  std::vector<std::uint8_t> hot_flag_;
  std::vector<std::uint32_t> hot_pixels_;

  double tau_us_ = 0.0;  // low-pass time constant at full intensity; 0 = off
  // Cache of the low-pass coefficients for the last (dt, tau).
  double cache_dt_us_ = -1.0, cache_tau_us_ = -1.0, cache_a_ = 0.0, cache_g_ = 0.0;

  std::mt19937_64 noise_rng_;
  std::vector<Event> pending_;
  EventSensorStats stats_;
};

}  // namespace rallies::sim
