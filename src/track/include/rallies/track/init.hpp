#pragma once
// Initialisation as in the paper: a Levenberg-Marquardt fit (Ceres) of the state at t0 to the first
// N measurements through the flight model, then the filter starts at t0 with the fit's covariance
// and replays those N measurements, so that the covariance it carries is consistent with the data
// it has seen.
#include <optional>
#include <vector>

#include "rallies/track/ekf.hpp"

namespace rallies::track {

/// A 3D measurement of the ball (triangulated detections), with an optional velocity.
struct Measurement {
  double t_s = 0;
  Vec3 p_m{0, 0, 0};
  Mat3 cov_p_m2 = Mat3::Identity() * 1e-6;
  std::optional<Vec3> v_mps;
  Mat3 cov_v_m2ps2 = Mat3::Identity() * 0.01;
  std::optional<Vec3> w_radps;  ///< spin, e.g. from the labelling pipeline
  Mat3 cov_w_rad2ps2 = Mat3::Identity() * 100.0;
};

struct InitConfig {
  /// Spin prior (zero mean, this standard deviation per axis): a few milliseconds of positions
  /// hardly show the spin.
  double spin_prior_radps = 150.0;
  int max_iterations = 50;
  /// The fit fails (InitResult::ok false) when its position residual RMS exceeds this many of
  /// the measurements' own position sigmas (RMS over them): a window that spans a racket hit,
  /// or holds a false measurement, that no single flight explains.
  double max_rms_sigmas = 5.0;
};

struct InitResult {
  bool ok = false;
  BallEstimate estimate;  ///< at the first measurement's time
  double rms_m = 0;       ///< position residual RMS of the fit
  int iterations = 0;
};

/// Fits the state at `measurements.front().t_s`. Needs at least 2 measurements in time order
/// (with two, the spin prior makes the problem determined); a measurement that is not finite is
/// an Error.
InitResult fitInitialState(const physics::Propagator& prop,
                           const std::vector<Measurement>& measurements,
                           const InitConfig& config = {});

/// Fits, initialises `ekf` at t0 and replays the measurements (positions, velocities, spins).
InitResult initialiseFilter(BallEkf& ekf, const std::vector<Measurement>& measurements,
                            const InitConfig& config = {});

}  // namespace rallies::track
