#pragma once
// The bounce-prediction study (tracking_eval.hpp, the paper's section V-B) on the learned
// detector's own measurements: simulated recordings go through the detector in every event camera
// (eval::detectorMeasurements, 400 Hz, crops placed at the truth or by the tracker's own
// prediction: `measure.placement`), and each table bounce of the truth's contact list whose
// flight is long enough is predicted `horizon` before it after an LM initialisation over `init`,
// once with positions and velocities and once with positions only. The same segments are also
// predicted from the stand-in measurements of tracking_eval.hpp (exact projections of the truth
// plus Gaussian noise at the paper's detector errors) on the same tick times, so the two compare
// directly.
#include <array>
#include <filesystem>
#include <functional>
#include <vector>

#include "rallies/eval/detector_tracking.hpp"
#include "rallies/eval/tracking_eval.hpp"

namespace rallies::eval {

struct DetectorBounceConfig {
  DetectorTrackingConfig measure;  ///< detector settings, tick period, assumed noise
  std::vector<double> init_ms{10};
  std::vector<double> horizons_ms{50, 100};
  track::EkfConfig ekf;
  std::uint64_t seed = 1;  ///< noise of the stand-in measurements
  /// The filter's model is off the recordings' physics as in TrackingEvalConfig: its drag is this
  /// share lower and its Magnus coefficient this share higher than the truth's
  /// (measure.environment).
  double mismatch = 0.05;
  /// Update-rate study: the measurements of every n-th tick (400 Hz / n), initialised over
  /// rate_study_init_ms and predicting rate_study_horizon_ms ahead.
  std::vector<int> rate_divisors{4, 2, 1};
  double rate_study_init_ms = 10;
  double rate_study_horizon_ms = 100;
};

enum class DetectorBounceSource : std::uint8_t {
  DetectorPositionVelocity,
  DetectorPosition,
  StandInPositionVelocity,
  StandInPosition,
};
inline constexpr int kDetectorBounceSources = 4;
const char* toString(DetectorBounceSource s);

struct DetectorBounceResult {
  std::size_t recordings = 0;
  std::size_t segments = 0;  ///< table bounces with a flight of at least min_flight_ms before
  /// The longest initialisation + horizon of the table or of the rate study, plus 2 ms.
  double min_flight_ms = 0;
  std::vector<double> init_ms;
  std::vector<double> horizons_ms;
  /// [source][init][horizon]
  std::vector<std::vector<std::vector<BounceErrors>>> table;
  struct RatePoint {
    double rate_hz = 0;
    std::array<BounceErrors, kDetectorBounceSources> errors;  ///< per DetectorBounceSource
  };
  std::vector<RatePoint> rates;
  /// The detector's measurements over all recordings, against the truth.
  MeanStd position_error_mm, velocity_error_mps;
  double median_position_error_mm = 0;
  std::size_t measurements = 0;
  std::size_t ticks = 0, searches = 0;  ///< searches: full-frame (Tracker placement)
  double wall_s = 0;
};

/// Throws Error when a recording has no truth, when no segment qualifies, or on empty cells.
DetectorBounceResult evaluateDetectorBounces(detect::Detector& model,
                                             const std::vector<std::filesystem::path>& recordings,
                                             const DetectorBounceConfig& config,
                                             const std::function<void(double)>& progress = {});

}  // namespace rallies::eval
