#pragma once
// Every stage of the labelling pipeline against a simulated recording's exact truth (truth.h5):
// what the paper could not measure on its real recordings.
#include <filesystem>
#include <string>
#include <vector>

#include "rallies/label/labeller.hpp"

namespace rallies::label {

/// Mean, median, 95th percentile and count of a set of errors.
struct ErrorStats {
  double mean = 0;
  double median = 0;
  double p95 = 0;
  double max = 0;
  std::size_t n = 0;
};
ErrorStats errorStats(std::vector<double> values);

struct DetectionCheck {
  std::string camera;       ///< empty: all cameras together
  std::size_t visible = 0;  ///< frames whose ball is in the image and at least 80 % visible
  std::size_t found = 0;    ///< of those, with a candidate within the tolerance
  std::size_t candidates = 0;
  std::size_t true_candidates = 0;  ///< candidates within the tolerance of the ball
  std::size_t used = 0;             ///< candidates the triangulation used
  std::size_t true_used = 0;
  ErrorStats centre_error_px;  ///< of the true candidates
  [[nodiscard]] double recall() const { return visible ? double(found) / double(visible) : 0; }
  [[nodiscard]] double precision() const {
    return candidates ? double(true_candidates) / double(candidates) : 0;
  }
  [[nodiscard]] double usedPrecision() const { return used ? double(true_used) / double(used) : 0; }
};

/// A missed ball or a false candidate, for looking at what the detector got wrong.
struct DetectionError {
  enum class Kind : std::uint8_t { Miss, False };
  std::string camera;
  TimeUs trigger_us = 0;
  Kind kind = Kind::Miss;
  Vec2 candidate_px{0, 0};  ///< False only
  double candidate_radius_px = 0;
  Vec2 truth_px{0, 0};
  double truth_radius_px = 0;
  double truth_occluded = 0;
  bool used = false;  ///< False only: the triangulation used it
};

struct EventCameraCheck {
  std::string camera;
  std::size_t labels = 0;  ///< label samples compared (truth visible, label exists)
  ErrorStats centre_error_px;
  ErrorStats radius_error_px;     ///< absolute
  ErrorStats velocity_angle_deg;  ///< where the truth moves faster than 0.5 px/ms
  ErrorStats velocity_error_px_per_ms;
  double visibility_agreement = 0;  ///< share of samples where label and truth agree
};

struct LabelCheck {
  std::vector<DetectionCheck> detection;         ///< per camera, then the total (camera "")
  std::vector<DetectionError> detection_errors;  ///< every miss and false candidate
  ErrorStats triangulation_error_mm;
  ErrorStats triangulation_error_near_contact_mm;  ///< points within 5 ms of a contact
  ErrorStats fit_rms_mm;         ///< per-axis residual RMS of every segment and axis
  double fit_rms_pooled_mm = 0;  ///< RMS of every residual of every segment and axis
  ErrorStats position_error_mm;  ///< 1 kHz trajectory against truth
  ErrorStats velocity_error_mps;
  ErrorStats velocity_error_away_mps;  ///< at least 5 ms away from any contact
  std::size_t truth_samples = 0;       ///< 1 kHz truth samples during play
  std::size_t labelled_samples = 0;    ///< of those, covered by a segment
  ContactMatch contacts;               ///< automatic against the recording's list
  double contact_tolerance_ms = 5.0;
  std::vector<EventCameraCheck> event_cameras;
  double detection_tolerance_px = 0;
};

/// Compares a result with the recording's truth. Throws Error when truth.h5 (or the frame-camera
/// truth, written by `rallies simulate --frames`) is missing.
LabelCheck checkLabels(const sim::RecordingInfo& recording, const LabelResult& result);

}  // namespace rallies::label
