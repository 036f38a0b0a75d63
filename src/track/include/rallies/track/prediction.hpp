#pragma once
// Predictions from a state estimate: the next table bounce (time, point, with covariance) and the
// state where the ball crosses a hitting plane x = const. Covariances are first order: the
// Jacobian of the predicted quantities with respect to the state, by central differences of the
// propagator, applied to the estimate's covariance.
#include "rallies/track/ekf.hpp"

namespace rallies::track {

struct BouncePrediction {
  bool found = false;
  double t_s = 0;
  Vec3 p_m{0, 0, 0};         ///< ball centre at the bounce
  physics::BallState after;  ///< just after the bounce
  double var_t_s2 = 0;
  Mat3 cov_p_m2 = Mat3::Zero();  ///< of the bounce point
  /// Whether var_t_s2 and cov_p_m2 hold the uncertainty: false (both zero) when a slightly
  /// perturbed flight does not meet the table within the horizon (a bounce at the table's edge,
  /// or one the net may stop), where the first-order uncertainty is not defined.
  bool has_covariance = false;
};

/// The next table bounce within `horizon_s` of the estimate's time (net and floor contacts on
/// the way are resolved, not predicted).
BouncePrediction predictBounce(const physics::Propagator& prop, const BallEstimate& estimate,
                               double horizon_s, const EkfConfig& config = {});

struct PlanePrediction {
  bool found = false;
  double t_s = 0;
  physics::BallState state;      ///< when the centre crosses x = plane_x_m
  Mat3 cov_p_m2 = Mat3::Zero();  ///< of the crossing point
  double var_t_s2 = 0;
  /// As BouncePrediction::has_covariance: false when a perturbed flight misses the plane.
  bool has_covariance = false;
};

/// The first crossing of the plane x = `plane_x_m` within `horizon_s`, bouncing on the way.
PlanePrediction predictAtPlane(const physics::Propagator& prop, const BallEstimate& estimate,
                               double plane_x_m, double horizon_s, const EkfConfig& config = {});

}  // namespace rallies::track
