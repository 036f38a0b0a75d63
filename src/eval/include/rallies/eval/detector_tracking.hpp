#pragma once
// The 3D measurements the learned detector gives the tracker, on a recording with truth: every
// `period_us` (400 Hz by default) each event camera's window goes through the detector in crop
// mode, the most confident answers of at least two cameras are triangulated (core::triangulate,
// robust) and their image velocities turned into a 3D velocity (core::triangulateVelocity); these
// measurements feed a track::BallTracker. Where the crops go (`placement`):
//   - Truth: around the true ball plus a placement error (as eval::evaluateDetector), cameras
//     where the ball is not visible left out: the detector's accuracy alone;
//   - Tracker: the closed loop of a real system: around the tracker's own prediction projected
//     into each camera (the last measurement, moved on by its velocity, while the tracker
//     collects its initialisation); when nothing was measured for `lost_after_us`, a full-frame
//     search of every camera every `acquire_period_us` until the ball is found again. No truth
//     is used to place anything.
// Errors against the simulator's 3D truth (truth.h5 "ball", linearly interpolated): of the
// measurements themselves, and of the tracker's estimate after each update.
#include <filesystem>
#include <string>

#include "rallies/eval/detector_eval.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/track/tracker.hpp"

namespace rallies::eval {

enum class CropPlacement : std::uint8_t { Truth, Tracker };
const char* toString(CropPlacement p);
/// "truth" or "tracker"; throws Error naming the accepted values otherwise.
CropPlacement parseCropPlacement(const std::string& s);

struct DetectorTrackingConfig {
  DetectorEvalConfig detector;  ///< crop size, placement error (Truth), threshold
  CropPlacement placement = CropPlacement::Truth;
  TimeUs lost_after_us = 20000;      ///< Tracker: no measurement for this long: search
  TimeUs acquire_period_us = 10000;  ///< Tracker: full-frame search period while lost
  TimeUs period_us = 2500;           ///< 400 Hz
  double pixel_sigma_px = 0.6;       ///< assumed detection noise per axis (triangulation weights)
  double velocity_sigma_px_per_ms = 0.74;
  physics::Environment environment;
  track::TrackerConfig tracker;
};

struct DetectorTrackingResult {
  std::size_t ticks = 0;
  std::size_t measured = 0;  ///< ticks with a triangulated measurement
  std::size_t with_velocity = 0;
  MeanStd position_error_mm, velocity_error_mps;                  ///< the measurements
  MeanStd tracked_position_error_mm, tracked_velocity_error_mps;  ///< the tracker's estimate
  double median_position_error_mm = 0;
  int segments = 0;
  std::size_t searches = 0, lost_ticks = 0;  ///< Tracker placement (DetectorMeasurements)
};

/// The detector's 3D measurements of one recording, one per tick where at least two cameras
/// answered and the answers triangulate, with their errors against the truth.
struct DetectorMeasurements {
  std::vector<track::Measurement> measurements;  ///< in time order; velocity where it solves
  std::vector<double> position_error_mm;         ///< per measurement
  std::vector<double> velocity_error_mps;        ///< per measurement with a velocity
  std::size_t ticks = 0;                         ///< ticks tried
  std::size_t searches = 0;    ///< Tracker: ticks with a full-frame search of every camera
  std::size_t lost_ticks = 0;  ///< Tracker: ticks lost between searches (nothing run)
};
DetectorMeasurements detectorMeasurements(detect::Detector& model,
                                          const std::filesystem::path& recording,
                                          const DetectorTrackingConfig& config);

DetectorTrackingResult evaluateDetectorTracking(detect::Detector& model,
                                                const std::filesystem::path& recording,
                                                const DetectorTrackingConfig& config);

}  // namespace rallies::eval
