#pragma once
// Tracking a recording's detections after the fact (`rallies track`): per time step the cameras'
// detections are gated against the tracker's prediction, associated and triangulated
// (track::associate), fed to the BallTracker, and after each update the next table bounce is
// predicted from the current estimate. When the gate has let nothing through for a while (the
// ball was hit), the detections are associated without it and the tracker finds the new flight.
// Accept-then-generate over a whole sequence.
#include <optional>
#include <span>
#include <vector>

#include "rallies/track/association.hpp"
#include "rallies/track/tracker.hpp"

namespace rallies::track {

/// The detections of every camera at one time.
struct TimedDetections {
  double t_s = 0;
  std::vector<CameraDetection> detections;
};

struct OfflineTrackConfig {
  TrackerConfig tracker;
  AssociationConfig association;
  double bounce_horizon_s = 0.5;  ///< how far ahead the next bounce is looked for
  /// Floor of the gate's position covariance (per axis, m): the prediction's own covariance can
  /// be tighter than the detector's errors justify.
  double gate_floor_m = 0.01;
  /// When the gate has let nothing through, and the tracker has kept no measurement, for this
  /// long (a racket hit: the ball left the predicted flight), the step's detections are
  /// associated without the gate, so that the tracker sees the new flight and starts a segment
  /// on it.
  double ungated_after_s = 0.01;
};

/// What the tracker knew after one time step.
struct TrackPoint {
  double t_s = 0;
  std::optional<Measurement> measurement;  ///< the step's 3D measurement, if any
  /// Its velocity was left out, faster than AssociationConfig::max_speed_mps.
  bool velocity_dropped = false;
  Accepted accepted = Accepted::Collected;  ///< what the tracker did with it (when measured)
  std::optional<BallEstimate> estimate;     ///< after the step (when tracking)
  int segment = 0;                          ///< the tracker's segment count so far
  std::optional<BouncePrediction> bounce;   ///< the next bounce, from the estimate
};

/// Tracks the steps (in time order) seen by `cameras`; an empty step is allowed.
std::vector<TrackPoint> trackDetections(std::span<const CameraModel> cameras,
                                        std::span<const TimedDetections> steps,
                                        const physics::Environment& environment,
                                        const OfflineTrackConfig& config = {});

}  // namespace rallies::track
