#include "rallies/sim/shot_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rallies/physics/root.hpp"

namespace rallies::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

physics::Propagator makeLandingPropagator(const physics::Environment& env) {
  physics::Environment plane = env;
  // A table without edges: the residual stays defined for landings beyond the real table.
  plane.table.length_m = 1e4;
  plane.table.width_m = 1e4;
  physics::PropagatorOptions opt;
  opt.contacts = physics::maskOf(physics::ContactType::Table);
  opt.rest_speed_mps = 0.0;
  return physics::Propagator(plane, opt);
}

/// Lower-arc elevation of a drag-free ball reaching horizontal distance `d_m` and height change
/// `h_m` at `speed_mps` under gravity `g`; 45 degrees when out of reach.
double ballisticElevation(double d_m, double h_m, double speed_mps, double g) {
  const double v2 = speed_mps * speed_mps;
  const double disc = v2 * v2 - g * (g * d_m * d_m + 2.0 * h_m * v2);
  if (disc < 0 || d_m < 1e-6) return 0.25 * kPi;
  return std::atan((v2 - std::sqrt(disc)) / (g * d_m));
}

/// First guess of the elevation for a shot over horizontal distance `dist_m` and height change
/// `rise_m`: the drag-free arc at the mean speed over the path (drag), with gravity shifted by the
/// topspin's Magnus pull.
double guessElevation(const physics::FlightParams& f, double dist_m, double rise_m,
                      double speed_mps, double topspin_radps) {
  const double kd = f.k_drag_per_m;
  const double v_eff =
      kd * dist_m > 1e-9 ? speed_mps * kd * dist_m / std::expm1(kd * dist_m) : speed_mps;
  const double g_eff =
      std::clamp(f.gravity_mps2 + 0.8 * f.k_magnus * topspin_radps * v_eff, 2.0, 400.0);
  return ballisticElevation(dist_m, rise_m, v_eff, g_eff);
}

}  // namespace

Vec3 ShotSpin::world(double azimuth_rad) const {
  const Vec3 d(std::cos(azimuth_rad), std::sin(azimuth_rad), 0.0);
  const Vec3 top = Vec3::UnitZ().cross(d);
  return topspin_radps * top + sidespin_radps * Vec3::UnitZ() + corkspin_radps * d;
}

ShotSolver::ShotSolver(const physics::Environment& env, ShotSolverOptions options)
    : env_(env), opt_(options), landing_(makeLandingPropagator(env)) {}

physics::BallState ShotSolver::launchState(const Vec3& hit_m, double speed_mps, double azimuth_rad,
                                           double elevation_rad, const ShotSpin& spin) const {
  physics::BallState s;
  s.p_m = hit_m;
  const double c = std::cos(elevation_rad);
  s.v_mps = speed_mps *
            Vec3(c * std::cos(azimuth_rad), c * std::sin(azimuth_rad), std::sin(elevation_rad));
  s.w_radps = spin.world(azimuth_rad);
  return s;
}

double ShotSolver::reach(const Vec3& hit_m, const Vec2& aim_xy, double speed_mps,
                         const ShotSpin& spin) const {
  const Vec2 d = aim_xy - hit_m.head<2>();
  const auto l =
      landOnPlane(launchState(hit_m, speed_mps, std::atan2(d.y(), d.x()), 40.0 * kPi / 180.0, spin),
                  opt_.max_flight_s);
  if (!l) return std::numeric_limits<double>::infinity();
  return (l->before.p_m.head<2>() - hit_m.head<2>()).norm();
}

std::optional<ShotSolver::Crossing> ShotSolver::crossPlaneX(const physics::BallState& s0,
                                                            double x_m, double max_s) const {
  const auto& f = env_.flight;
  const double h = 1e-3;
  physics::BallState s = s0;
  double t = 0;
  double g0 = s.p_m.x() - x_m;
  if (g0 == 0) return Crossing{s, 0.0};
  while (t < max_s) {
    const double step = std::min(h, max_s - t);
    const physics::BallState next = physics::rk4Step(f, s, step);
    const double g1 = next.p_m.x() - x_m;
    if ((g0 > 0) != (g1 > 0) || g1 == 0) {
      // Regula falsi on the step length.
      const double b = physics::illinoisRoot(
          [&](double tau) { return physics::rk4Step(f, s, tau).p_m.x() - x_m; }, 0.0, step, g0, g1,
          1e-12);
      return Crossing{physics::rk4Step(f, s, b), t + b};
    }
    s = next;
    g0 = g1;
    t += step;
  }
  return std::nullopt;
}

double ShotSolver::netClearance(const physics::BallState& s, double max_s) const {
  const auto c = crossPlaneX(s, 0.0, max_s);
  if (!c) return -kInf;
  return c->state.p_m.z() - env_.flight.radius_m - env_.table.surface_z_m - env_.table.net_height_m;
}

template <typename Residual>
std::optional<ShotSolution> ShotSolver::newton(const Vec3& hit_m, double speed_mps,
                                               const ShotSpin& spin, double az0, double el0,
                                               const Residual& residual) const {
  struct Eval {
    Vec2 r;
    Vec3 reached;
    double t;
  };
  const auto eval = [&](double az, double el) -> std::optional<Eval> {
    if (!(std::abs(el) < 1.45)) return std::nullopt;
    Vec2 r;
    Vec3 reached;
    double t = 0;
    if (!residual(launchState(hit_m, speed_mps, az, el, spin), r, reached, t)) {
      return std::nullopt;
    }
    return Eval{r, reached, t};
  };
  double az = az0, el = el0;
  auto cur = eval(az, el);
  if (!cur) return std::nullopt;
  const double h = opt_.fd_step_rad;
  for (int it = 0; it <= opt_.max_iterations; ++it) {
    if (cur->r.norm() < opt_.tolerance_m) {
      ShotSolution sol;
      sol.launch = launchState(hit_m, speed_mps, az, el, spin);
      sol.azimuth_rad = az;
      sol.elevation_rad = el;
      sol.reached_m = cur->reached;
      sol.flight_time_s = cur->t;
      sol.error_m = cur->r.norm();
      sol.iterations = it;
      return sol;
    }
    if (it == opt_.max_iterations) break;
    const auto ea = eval(az + h, el);
    const auto ee = eval(az, el + h);
    if (!ea || !ee) return std::nullopt;
    Mat2 J;
    J.col(0) = (ea->r - cur->r) / h;
    J.col(1) = (ee->r - cur->r) / h;
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-14)) return std::nullopt;
    Vec2 step = -J.inverse() * cur->r;
    const double n = step.norm();
    if (n > opt_.max_step_rad) step *= opt_.max_step_rad / n;
    bool accepted = false;
    double lambda = 1.0;
    for (int ls = 0; ls < 8; ++ls, lambda *= 0.5) {
      const double az1 = az + lambda * step.x();
      const double el1 = el + lambda * step.y();
      const auto next = eval(az1, el1);
      if (next && next->r.norm() < cur->r.norm()) {
        az = az1;
        el = el1;
        cur = next;
        accepted = true;
        break;
      }
    }
    if (!accepted) return std::nullopt;
  }
  return std::nullopt;
}

std::optional<ShotSolution> ShotSolver::solveLanding(const Vec3& hit_m, const Vec2& target_xy,
                                                     double speed_mps, const ShotSpin& spin) const {
  const double r = env_.flight.radius_m;
  const auto residual = [&](const physics::BallState& s, Vec2& res, Vec3& reached, double& t) {
    const auto out = landing_.untilContact(s, 0.0, opt_.max_flight_s,
                                           physics::maskOf(physics::ContactType::Table));
    if (out.stop == physics::Stop::ReachedTime) return false;
    reached = out.contact.before.p_m;
    t = out.t_s;
    res = reached.head<2>() - target_xy;
    return true;
  };
  const Vec2 d = target_xy - hit_m.head<2>();
  const double dist = d.norm();
  const double az0 = std::atan2(d.y(), d.x());
  const double el0 = guessElevation(env_.flight, dist, env_.table.surface_z_m + r - hit_m.z(),
                                    speed_mps, spin.topspin_radps);
  for (const double del : {0.0, 0.12, -0.08}) {
    auto sol = newton(hit_m, speed_mps, spin, az0, el0 + del, residual);
    if (!sol) continue;
    sol->net_clearance_m = -kInf;
    if (hit_m.x() * sol->reached_m.x() < 0) {
      sol->net_clearance_m = netClearance(sol->launch, sol->flight_time_s);
    }
    return sol;
  }
  return std::nullopt;
}

std::optional<ShotSolver::Landing> ShotSolver::landOnPlane(const physics::BallState& s,
                                                           double max_s) const {
  const auto out =
      landing_.untilContact(s, 0.0, max_s, physics::maskOf(physics::ContactType::Table));
  if (out.stop == physics::Stop::ReachedTime) return std::nullopt;
  return Landing{out.contact.before, out.contact.after, out.t_s};
}

std::optional<ShotSolver::ServeSolution> ShotSolver::solveServe(
    const Vec3& hit_m, const Vec2& first_xy, double second_x, const ShotSpin& spin,
    double speed_min_mps, double speed_max_mps) const {
  struct Eval {
    ServeSolution s;
    double f = 0;  ///< second bounce x minus second_x
  };
  const auto eval = [&](double v) -> std::optional<Eval> {
    const auto shot = solveLanding(hit_m, first_xy, v, spin);
    if (!shot) return std::nullopt;
    const auto first = landOnPlane(shot->launch, opt_.max_flight_s);
    if (!first) return std::nullopt;
    const auto second = landOnPlane(first->after, opt_.max_flight_s);
    if (!second) return std::nullopt;
    Eval e;
    e.s.shot = *shot;
    e.s.after_first = first->after;
    e.s.first_bounce_t_s = first->dt_s;
    e.s.second_bounce_m = second->before.p_m;
    e.s.net_clearance_m = netClearance(first->after, second->dt_s);
    e.f = second->before.p_m.x() - second_x;
    return e;
  };
  const double span = speed_max_mps - speed_min_mps;
  double va = speed_min_mps + 0.3 * span, vb = speed_min_mps + 0.7 * span;
  if (span < 1e-9) va = vb = speed_min_mps;
  auto ea = eval(va);
  if (!ea) return std::nullopt;
  if (span < 1e-9) return std::abs(ea->f) < 0.005 ? std::optional(ea->s) : std::nullopt;
  auto eb = eval(vb);
  if (!eb) return std::nullopt;
  for (int it = 0; it < 15; ++it) {
    if (std::abs(eb->f) < 0.005) return eb->s;
    const double df = eb->f - ea->f;
    if (std::abs(df) < 1e-12) return std::nullopt;
    double vc = vb - eb->f * (vb - va) / df;
    // Keep inside the allowed speeds, at most a third of the range per step.
    vc = std::clamp(vc, vb - span / 3, vb + span / 3);
    vc = std::clamp(vc, speed_min_mps, speed_max_mps);
    if (std::abs(vc - vb) < 1e-9) return std::nullopt;  // pinned at a bound
    auto ec = eval(vc);
    if (!ec) return std::nullopt;
    va = vb;
    ea = eb;
    vb = vc;
    eb = ec;
  }
  return std::nullopt;
}

std::optional<ShotSolution> ShotSolver::solveNetPoint(const Vec3& hit_m, const Vec2& target_yz,
                                                      double speed_mps,
                                                      const ShotSpin& spin) const {
  const auto residual = [&](const physics::BallState& s, Vec2& res, Vec3& reached, double& t) {
    const auto c = crossPlaneX(s, 0.0, opt_.max_flight_s);
    if (!c) return false;
    reached = c->state.p_m;
    t = c->dt_s;
    res = Vec2(reached.y(), reached.z()) - target_yz;
    return true;
  };
  const Vec2 d(-hit_m.x(), target_yz.x() - hit_m.y());
  const double dist = d.norm();
  const double az0 = std::atan2(d.y(), d.x());
  const double el0 =
      guessElevation(env_.flight, dist, target_yz.y() - hit_m.z(), speed_mps, spin.topspin_radps);
  for (const double del : {0.0, 0.1, -0.1}) {
    auto sol = newton(hit_m, speed_mps, spin, az0, el0 + del, residual);
    if (!sol) continue;
    sol->net_clearance_m = sol->reached_m.z() - env_.flight.radius_m - env_.table.surface_z_m -
                           env_.table.net_height_m;
    return sol;
  }
  return std::nullopt;
}

}  // namespace rallies::sim
