#pragma once
// From the event cameras' detections at one time step to a 3D measurement: gating against the
// tracker's prediction, association across cameras, triangulation of the position and of the
// velocity from the image-plane velocities. Cameras may be missing at any time; each may report
// several candidates (a false detection on a player, say).
#include <optional>
#include <span>
#include <vector>

#include "rallies/core/triangulation.hpp"
#include "rallies/track/init.hpp"

namespace rallies::track {

/// One detection of the ball in one camera (the detector's output, in pixels).
struct CameraDetection {
  std::size_t camera = 0;  ///< index into the camera list
  Vec2 uv_px{0, 0};
  std::optional<Vec2> velocity_px_per_ms;
  double confidence = 1.0;
};

struct AssociationConfig {
  double pixel_sigma_px = 0.6;             ///< detection noise per axis
  double velocity_sigma_px_per_ms = 0.74;  ///< image-velocity noise per axis
  double min_confidence = 0.1;
  /// Gate: a detection is a candidate when its squared Mahalanobis distance to the projected
  /// prediction (prediction covariance projected, plus the pixel noise) is below this (chi^2,
  /// 2 dof: 13.8 = 99.9 %).
  double gate_chi2 = 13.8;
  double inlier_px = 3.0;  ///< triangulation consistency across cameras
  /// A velocity from the cameras' image velocities faster than this is left out (the position
  /// is kept): no table-tennis ball flies at half of it, and an impossible speed would throw the
  /// filter's flight model far off (image velocities in another unit, a damaged file).
  double max_speed_mps = 60.0;
};

/// The prediction to gate with: position and its covariance.
struct GatePrediction {
  Vec3 p_m{0, 0, 0};
  Mat3 cov_m2 = Mat3::Identity();
};

struct Association {
  std::optional<Measurement> measurement;  ///< empty: fewer than two consistent cameras
  std::vector<std::size_t> used;           ///< indices of the detections used
  int gated_out = 0;                       ///< detections outside the gate
  /// The image velocities gave a speed above max_speed_mps: the measurement has no velocity.
  bool velocity_dropped = false;
};

/// Associates and triangulates the detections of one time step `t_s`. Without a prediction every
/// detection above the confidence threshold is a candidate and the triangulation's consensus
/// picks (the start of a track).
Association associate(std::span<const CameraModel> cameras,
                      std::span<const CameraDetection> detections, double t_s,
                      const std::optional<GatePrediction>& prediction,
                      const AssociationConfig& config = {});

}  // namespace rallies::track
