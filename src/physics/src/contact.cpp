#include "rallies/physics/contact.hpp"

#include <algorithm>

namespace rallies::physics {

ReboundResult rebound(const BallState& before, const Vec3& n, const Vec3& surface_velocity_mps,
                      const ContactParams& params, double radius_m) {
  const double r = radius_m;
  const double e = params.restitution;
  const Vec3 v_rel = before.v_mps - surface_velocity_mps;
  const double v_n = v_rel.dot(n);
  const Vec3 v_t = v_rel - v_n * n;
  // Velocity of the contact point (at -r n from the centre) relative to the surface.
  const Vec3 v_s = v_t - r * before.w_radps.cross(n);
  const double slip = v_s.norm();
  ReboundResult out;
  constexpr double kRollingAlpha = 0.4;
  double alpha = kRollingAlpha;
  if (slip > 1e-12) alpha = params.friction * (1.0 + e) * std::abs(v_n) / slip;
  out.rolling = alpha >= kRollingAlpha;
  alpha = std::min(alpha, kRollingAlpha);
  out.alpha = alpha;
  out.after.p_m = before.p_m;
  const Vec3 v_t_after = v_t - alpha * v_s;
  out.after.v_mps = v_t_after - e * v_n * n + surface_velocity_mps;
  out.after.w_radps = before.w_radps + (1.5 * alpha / r) * n.cross(v_s);
  return out;
}

ReboundResult racketRebound(const BallState& before, const RacketState& racket,
                            const ContactParams& params, double radius_m) {
  return rebound(before, racket.normal.normalized(), racket.velocity_mps, params, radius_m);
}

Vec3 mirrorLaw(const Vec3& v_mps, const Vec3& n, const Vec3& racket_velocity_mps, double e) {
  const Vec3 u = n.normalized();
  return v_mps + (1.0 + e) * u * u.dot(racket_velocity_mps - v_mps);
}

}  // namespace rallies::physics
