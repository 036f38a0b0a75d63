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
  Vec2 mean_offset_px{0, 0};   ///< mean of candidate minus truth centre, true candidates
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
  /// Mean of label minus truth centre (x, y): the labels' systematic part, which a detector
  /// trained on them learns too.
  Vec2 mean_offset_px{0, 0};
  ErrorStats radius_error_px;     ///< absolute
  ErrorStats velocity_angle_deg;  ///< where the truth moves faster than 0.5 px/ms
  ErrorStats velocity_error_px_per_ms;
  double visibility_agreement = 0;  ///< share of samples where label and truth agree
};

/// One segment's spin against the truth.
struct SpinSegmentCheck {
  int segment = -1;
  double truth_rps = 0;  ///< |w| / 2 pi of the truth at the middle of the segment's orientations
  SpinStatus status = SpinStatus::TooFew;
  int orientations = 0;            ///< identified ones given to the regression
  double magnitude_error_rps = 0;  ///< ||w| - |w_true|| / 2 pi, when not TooFew
  /// |(|w| - |w_true|)| / |w_true|, when not TooFew and the truth spins at least 1 rps (NaN
  /// otherwise: a ball without spin has no relative error).
  double magnitude_error_pct = 0;
  double axis_error_deg = 0;  ///< angle between w and w_true, when not TooFew
  /// Reported ok but off by more than 25 % or 25 degrees (an alias taken for the spin).
  [[nodiscard]] bool wrong() const {
    if (status != SpinStatus::Ok) return false;
    if (truth_rps < 1.0) return magnitude_error_rps > 2.0;
    return magnitude_error_pct > 25 || axis_error_deg > 25;
  }
};

/// Spin rows summarised for a range of true spin rates.
struct SpinBin {
  double lo_rps = 0;
  double hi_rps = 0;
  std::size_t segments = 0;  ///< observed (at least one identified orientation)
  std::size_t ok = 0;
  std::size_t ambiguous = 0;  ///< flagged
  std::size_t too_few = 0;
  std::size_t wrong = 0;           ///< ok but off by more than 25 % or 25 degrees
  ErrorStats magnitude_error_pct;  ///< of the ok ones spinning at least 1 rps
  ErrorStats magnitude_error_rps;  ///< of the ok ones
  ErrorStats axis_error_deg;       ///< of the ok ones spinning at least 1 rps
};
/// Bins [0, 30), [30, 60), [60, 90), [90, 120), [120, inf) rps, then all spins up to 90 rps
/// (the target's range), then everything.
std::vector<SpinBin> summariseSpin(const std::vector<SpinSegmentCheck>& rows);

struct LabelCheck {
  std::vector<DetectionCheck> detection;         ///< per camera, then the total (camera "")
  std::vector<DetectionError> detection_errors;  ///< every miss and false candidate
  ErrorStats triangulation_error_mm;
  Vec3 triangulation_mean_offset_mm{0, 0, 0};  ///< mean of point minus truth (away from contacts)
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
  std::size_t segments = 0;            ///< fitted segments
  std::vector<SpinSegmentCheck> spin;  ///< segments with at least one identified orientation
};

/// Throws the Error checkLabels would throw for a recording without the truth it needs: truth.h5,
/// its `ball` table and the frame-camera truth of each of its frame cameras (written by `rallies
/// simulate --frames`). For a check to be refused before the labelling's work.
void requireCheckTruth(const sim::RecordingInfo& recording);

/// Compares a result with the recording's truth. Throws Error when truth.h5 (or the frame-camera
/// truth, written by `rallies simulate --frames`) is missing.
LabelCheck checkLabels(const sim::RecordingInfo& recording, const LabelResult& result);

}  // namespace rallies::label
