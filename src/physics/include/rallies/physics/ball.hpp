#pragma once
// Ball state and free flight: gravity, quadratic drag and the Magnus force (Nakashima et al.),
//   dp/dt = v,  dv/dt = -g e_z - k_d |v| v + k_m (w x v),  dw/dt = -k_w w.
#include "rallies/core/table.hpp"
#include "rallies/core/types.hpp"

namespace rallies::physics {

struct BallState {
  Vec3 p_m = Vec3::Zero();      ///< centre position
  Vec3 v_mps = Vec3::Zero();    ///< velocity
  Vec3 w_radps = Vec3::Zero();  ///< spin (angular velocity); topspin along +x is w_y > 0
};

/// Per-unit-mass flight coefficients. Defaults are the values fitted on the real SpinDOE
/// flights by `rallies physics fit` (provenance in docs/physics.md).
struct FlightParams {
  double gravity_mps2 = 9.81;
  double k_drag_per_m = 0.1500;   ///< k_d = rho C_D A / (2 m)
  double k_magnus = 0.002725;     ///< k_m = rho C_M A r / (2 m), dimensionless
  double spin_decay_per_s = 0.0;  ///< k_w
  double radius_m = kBallRadiusM;
};

/// Time derivative of the state (dv/dt and dw/dt; dp/dt is v).
template <typename T>
struct Derivative {
  Eigen::Matrix<T, 3, 1> dp, dv, dw;
};

template <typename T>
Derivative<T> flightDerivative(const FlightParams& f, const Eigen::Matrix<T, 3, 1>& v,
                               const Eigen::Matrix<T, 3, 1>& w) {
  using std::sqrt;
  Derivative<T> d;
  d.dp = v;
  const T speed = sqrt(v.squaredNorm() + T(1e-300));
  d.dv = -T(f.k_drag_per_m) * speed * v + T(f.k_magnus) * w.cross(v);
  d.dv.z() -= T(f.gravity_mps2);
  d.dw = -T(f.spin_decay_per_s) * w;
  return d;
}

/// Acceleration of a ball in flight.
inline Vec3 acceleration(const FlightParams& f, const BallState& s) {
  return flightDerivative<double>(f, s.v_mps, s.w_radps).dv;
}

/// One classical Runge-Kutta step of length h_s (no contacts).
BallState rk4Step(const FlightParams& f, const BallState& s, double h_s);

/// Kinetic energy per unit mass (translation + rotation of a thin shell, I = 2/3 m r^2).
double kineticEnergyPerKg(const BallState& s, double radius_m);

}  // namespace rallies::physics
