#pragma once
// The 3D measurements the learned detector gives the tracker, on a recording with truth: every
// `period_us` (400 Hz by default) each event camera's window goes through the detector (crop
// mode, as eval::evaluateDetector: a crop around the true ball plus a placement error, standing
// in for the tracker's prediction), the most confident answers of at least two cameras are
// triangulated (core::triangulate, robust) and their image velocities turned into a 3D velocity
// (core::triangulateVelocity); these measurements feed a track::BallTracker. Errors against the
// simulator's 3D truth (truth.h5 "ball", linearly interpolated): of the measurements themselves,
// and of the tracker's estimate after each update.
#include <filesystem>

#include "rallies/eval/detector_eval.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/track/tracker.hpp"

namespace rallies::eval {

struct DetectorTrackingConfig {
  DetectorEvalConfig detector;  ///< crop size, placement error, threshold
  TimeUs period_us = 2500;      ///< 400 Hz
  double pixel_sigma_px = 0.6;  ///< assumed detection noise per axis (triangulation weights)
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
};

/// The detector's 3D measurements of one recording, one per tick where at least two cameras
/// answered and the answers triangulate, with their errors against the truth.
struct DetectorMeasurements {
  std::vector<track::Measurement> measurements;  ///< in time order; velocity where it solves
  std::vector<double> position_error_mm;         ///< per measurement
  std::vector<double> velocity_error_mps;        ///< per measurement with a velocity
  std::size_t ticks = 0;                         ///< ticks tried
};
DetectorMeasurements detectorMeasurements(detect::Detector& model,
                                          const std::filesystem::path& recording,
                                          const DetectorTrackingConfig& config);

DetectorTrackingResult evaluateDetectorTracking(detect::Detector& model,
                                                const std::filesystem::path& recording,
                                                const DetectorTrackingConfig& config);

}  // namespace rallies::eval
