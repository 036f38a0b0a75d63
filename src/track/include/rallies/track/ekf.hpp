#pragma once
// Extended Kalman filter on the ball state x = [p, v, w] (position, velocity, spin) with the
// calibrated flight model (physics::Propagator: drag, Magnus, table/net/floor contacts) as its
// process model (the paper's section IV-B).
//
// Prediction integrates through contacts: the propagator locates a contact inside the step and
// applies the rebound. The covariance is carried through the step with the Jacobian of the whole
// step's flow map, by central differences of the propagator. Across a contact that is the
// linearisation of the discontinuous map (for perturbations that keep the contact inside the
// step), i.e. the saltation-corrected transition: the contact time's dependence on the state is
// included because every perturbed propagation finds its own contact.
#include <Eigen/Core>
#include <optional>

#include "rallies/physics/propagator.hpp"

namespace rallies::track {

using Vec9 = Eigen::Matrix<double, 9, 1>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

Vec9 toVector(const physics::BallState& s);
physics::BallState toState(const Vec9& x);

/// A state estimate at one time.
struct BallEstimate {
  double t_s = 0;
  physics::BallState state;
  Mat9 cov = Mat9::Identity();
};

struct EkfConfig {
  /// Process noise: white acceleration noise (m^2/s^3 spectral density) on the velocity, and a
  /// random walk on the spin (rad^2/s^3).
  double accel_noise_m2ps3 = 4.0;
  double spin_noise_rad2ps3 = 2.0e4;
  /// Measurements whose squared Mahalanobis distance exceeds this are rejected (chi^2, 3 dof:
  /// 16.27 is the 99.9 % quantile).
  double gate_chi2 = 16.27;
  /// Finite-difference steps of the transition Jacobian: position, velocity, spin.
  double eps_p_m = 1e-6;
  double eps_v_mps = 1e-5;
  double eps_w_radps = 1e-3;
  physics::PropagatorOptions propagator;
};

/// What an update did.
enum class UpdateResult : std::uint8_t {
  Accepted,
  Gated,           ///< rejected by the Mahalanobis gate
  NotInitialised,  ///< initialise() first
  BadInput,        ///< not finite, before the estimate's time, or a covariance that is not
                   ///< positive definite
};
const char* toString(UpdateResult r);

/// The transition Jacobian d x(t1) / d x(t0) of the propagator, by central differences.
Mat9 transitionJacobian(const physics::Propagator& prop, const physics::BallState& s, double t0_s,
                        double t1_s, const EkfConfig& config = {});

class BallEkf {
 public:
  explicit BallEkf(physics::Environment env = {}, EkfConfig config = {});

  void initialise(const BallEstimate& estimate);
  [[nodiscard]] bool initialised() const { return initialised_; }
  /// Propagates the estimate to `t_s` (no-op when not later than the estimate).
  void predict(double t_s);
  /// Measurement updates at `t_s` (predicted there first). Covariances in the measurement's units.
  UpdateResult updatePosition(double t_s, const Vec3& p_m, const Mat3& cov_m2);
  UpdateResult updateVelocity(double t_s, const Vec3& v_mps, const Mat3& cov_m2ps2);
  UpdateResult updateSpin(double t_s, const Vec3& w_radps, const Mat3& cov_rad2ps2);

  [[nodiscard]] const BallEstimate& estimate() const { return est_; }
  [[nodiscard]] const physics::Propagator& propagator() const { return prop_; }
  [[nodiscard]] const EkfConfig& config() const { return config_; }
  /// Squared Mahalanobis distance of the last update's innovation.
  [[nodiscard]] double lastMahalanobis2() const { return last_d2_; }

 private:
  UpdateResult update(double t_s, int block, const Vec3& z, const Mat3& R);
  physics::Propagator prop_;
  EkfConfig config_;
  BallEstimate est_;
  bool initialised_ = false;
  double last_d2_ = 0;
};

}  // namespace rallies::track
