#include "rallies/physics/ball.hpp"

namespace rallies::physics {

BallState rk4Step(const FlightParams& f, const BallState& s, double h) {
  const auto k1 = flightDerivative<double>(f, s.v_mps, s.w_radps);
  const Vec3 v2 = s.v_mps + 0.5 * h * k1.dv;
  const Vec3 w2 = s.w_radps + 0.5 * h * k1.dw;
  const auto k2 = flightDerivative<double>(f, v2, w2);
  const Vec3 v3 = s.v_mps + 0.5 * h * k2.dv;
  const Vec3 w3 = s.w_radps + 0.5 * h * k2.dw;
  const auto k3 = flightDerivative<double>(f, v3, w3);
  const Vec3 v4 = s.v_mps + h * k3.dv;
  const Vec3 w4 = s.w_radps + h * k3.dw;
  const auto k4 = flightDerivative<double>(f, v4, w4);
  BallState out;
  out.p_m = s.p_m + (h / 6.0) * (s.v_mps + 2.0 * v2 + 2.0 * v3 + v4);
  out.v_mps = s.v_mps + (h / 6.0) * (k1.dv + 2.0 * k2.dv + 2.0 * k3.dv + k4.dv);
  out.w_radps = s.w_radps + (h / 6.0) * (k1.dw + 2.0 * k2.dw + 2.0 * k3.dw + k4.dw);
  return out;
}

double kineticEnergyPerKg(const BallState& s, double radius_m) {
  return 0.5 * s.v_mps.squaredNorm() +
         0.5 * (2.0 / 3.0) * radius_m * radius_m * s.w_radps.squaredNorm();
}

}  // namespace rallies::physics
