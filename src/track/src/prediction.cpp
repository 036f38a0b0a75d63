#include "rallies/track/prediction.hpp"

#include <cmath>

namespace rallies::track {

namespace {

using Out4 = Eigen::Matrix<double, 4, 1>;  // t, x, y, z

double stepOf(int j, const EkfConfig& c) {
  return j < 3 ? c.eps_p_m : j < 6 ? c.eps_v_mps : c.eps_w_radps;
}

// First-order covariance of g(x) (4 outputs) around the estimate.
template <typename G>
Eigen::Matrix4d propagateCovariance(const G& g, const BallEstimate& e, const EkfConfig& c,
                                    bool& ok) {
  // Forward differences: 10 propagations instead of 18 keep a 200 ms prediction with its
  // covariance near 0.2 ms; their truncation error is far below the covariance's own.
  Eigen::Matrix<double, 4, 9> J;
  const Vec9 x0 = toVector(e.state);
  ok = true;
  const auto g0 = g(e.state);
  if (!g0) {
    ok = false;
    return Eigen::Matrix4d::Zero();
  }
  for (int j = 0; j < 9; ++j) {
    Vec9 xp = x0;
    xp(j) += stepOf(j, c);
    const auto a = g(toState(xp));
    if (!a) {
      ok = false;
      return Eigen::Matrix4d::Zero();
    }
    J.col(j) = (*a - *g0) / stepOf(j, c);
  }
  return J * e.cov * J.transpose();
}

}  // namespace

BouncePrediction predictBounce(const physics::Propagator& prop, const BallEstimate& e,
                               double horizon_s, const EkfConfig& c) {
  // The covariance's finite differences run with twice the integration step: their Jacobian is
  // that of a slightly coarser integrator (differences of 1e-4 relative), at half the cost.
  physics::PropagatorOptions coarse_opt = prop.options();
  coarse_opt.max_step_s *= 2.0;
  const physics::Propagator coarse(prop.environment(), coarse_opt);
  const auto bounce = [&](const physics::BallState& s) -> std::optional<Out4> {
    const auto r = coarse.untilContact(s, e.t_s, e.t_s + horizon_s,
                                       physics::maskOf(physics::ContactType::Table));
    if (r.stop != physics::Stop::Contact) return std::nullopt;
    Out4 o;
    o << r.t_s, r.contact.before.p_m;
    return o;
  };
  BouncePrediction out;
  const auto r = prop.untilContact(e.state, e.t_s, e.t_s + horizon_s,
                                   physics::maskOf(physics::ContactType::Table));
  if (r.stop != physics::Stop::Contact) return out;
  out.found = true;
  out.t_s = r.t_s;
  out.p_m = r.contact.before.p_m;
  out.after = r.contact.after;
  bool ok = false;
  const Eigen::Matrix4d C = propagateCovariance(bounce, e, c, ok);
  if (ok) {
    out.var_t_s2 = C(0, 0);
    out.cov_p_m2 = C.block<3, 3>(1, 1);
    out.has_covariance = true;
  }
  return out;
}

PlanePrediction predictAtPlane(const physics::Propagator& prop, const BallEstimate& e,
                               double plane_x_m, double horizon_s, const EkfConfig& c) {
  // Step along the trajectory and bisect the crossing.
  const double dt = 0.002;
  const auto crossing = [&](const physics::BallState& s0,
                            physics::BallState* at) -> std::optional<Out4> {
    physics::BallState s = s0;
    double t = e.t_s;
    const double side = s.p_m.x() - plane_x_m;
    if (side == 0) return std::nullopt;
    while (t < e.t_s + horizon_s) {
      const double t1 = std::min(t + dt, e.t_s + horizon_s);
      const auto r = prop.propagate(s, t, t1);
      if ((r.state.p_m.x() - plane_x_m) * side <= 0) {
        double lo = t, hi = t1;
        physics::BallState slo = s;
        for (int k = 0; k < 40; ++k) {
          const double mid = 0.5 * (lo + hi);
          const auto m = prop.propagate(slo, lo, mid);
          if ((m.state.p_m.x() - plane_x_m) * side > 0) {
            lo = mid;
            slo = m.state;
          } else {
            hi = mid;
          }
        }
        const auto fin = prop.propagate(slo, lo, hi);
        if (at) *at = fin.state;
        Out4 o;
        o << hi, fin.state.p_m;
        return o;
      }
      if (r.stop == physics::Stop::Rest) return std::nullopt;
      s = r.state;
      t = t1;
    }
    return std::nullopt;
  };
  PlanePrediction out;
  physics::BallState at;
  const auto o = crossing(e.state, &at);
  if (!o) return out;
  out.found = true;
  out.t_s = (*o)(0);
  out.state = at;
  bool ok = false;
  const Eigen::Matrix4d C = propagateCovariance(
      [&](const physics::BallState& s) { return crossing(s, nullptr); }, e, c, ok);
  if (ok) {
    out.var_t_s2 = C(0, 0);
    out.cov_p_m2 = C.block<3, 3>(1, 1);
    out.has_covariance = true;
  }
  return out;
}

}  // namespace rallies::track
