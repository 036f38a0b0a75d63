#include "rallies/physics/calibration.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>

#include <ceres/ceres.h>

#include "rallies/core/error.hpp"
#include "rallies/physics/propagator.hpp"

namespace rallies::physics {

const char* toString(SpinConvention c) {
  switch (c) {
    case SpinConvention::AsGiven:
      return "as-given";
    case SpinConvention::Negated:
      return "negated";
    case SpinConvention::SwappedXY:
      return "swapped-xy";
    case SpinConvention::SwappedXYNegated:
      return "swapped-xy-negated";
    case SpinConvention::Ignored:
      return "ignored";
    case SpinConvention::Perpendicular:
      return "perpendicular";
  }
  return "unknown";
}

Vec3 applyConvention(SpinConvention c, const Vec3& w, const Vec3& v_start) {
  switch (c) {
    case SpinConvention::Perpendicular: {
      if (v_start.norm() < 1e-9) return w;
      const Vec3 u = v_start.normalized();
      return w - w.dot(u) * u;
    }
    case SpinConvention::AsGiven:
      return w;
    case SpinConvention::Negated:
      return -w;
    case SpinConvention::SwappedXY:
      return {w.y(), w.x(), w.z()};
    case SpinConvention::SwappedXYNegated:
      return -Vec3(w.y(), w.x(), w.z());
    case SpinConvention::Ignored:
      return Vec3::Zero();
  }
  return w;
}

namespace {
Mat3 tiltMatrix(double tx, double ty) {
  return (Eigen::AngleAxisd(ty, Vec3::UnitY()) * Eigen::AngleAxisd(tx, Vec3::UnitX()))
      .toRotationMatrix();
}
}  // namespace

Vec3 GlobalConstants::toWorld(const Vec3& data_p) const {
  return tiltMatrix(tilt_x_rad, tilt_y_rad) * data_p + Vec3(0, 0, z_offset_m);
}

Vec3 GlobalConstants::toData(const Vec3& world_p) const {
  return tiltMatrix(tilt_x_rad, tilt_y_rad).transpose() * (world_p - Vec3(0, 0, z_offset_m));
}

Vec3 GlobalConstants::spinInWorld(SpinConvention c, const Vec3& measured,
                                  const Vec3& v_start) const {
  const Vec3 w = spin_scale * applyConvention(c, measured, v_start) / time_scale;
  const double angle = spin_rotation.norm();
  if (angle < 1e-15) return w;
  return Eigen::AngleAxisd(angle, spin_rotation / angle) * w;
}

GlobalConstants textbookConstants() {
  GlobalConstants g;
  g.k_drag_per_m = 0.14;
  g.k_magnus = 0.004;
  g.restitution = 0.88;
  g.friction = 0.25;
  g.z_offset_m = 0.02;
  return g;
}

Environment withConstants(Environment env, const GlobalConstants& g) {
  env.flight.k_drag_per_m = g.k_drag_per_m;
  env.flight.k_magnus = g.k_magnus;
  env.table_contact.restitution = g.restitution;
  env.table_contact.friction = g.friction;
  return env;
}

BounceSplit findBounce(const io::MeasuredFlight& f, double max_z_m) {
  BounceSplit out;
  const auto& p = f.p_m;
  const std::size_t n = p.size();
  if (n < 3) return out;
  for (std::size_t j = 1; j + 1 < n; ++j) {
    if (!(p[j].z() <= p[j - 1].z() && p[j].z() < p[j + 1].z())) continue;
    if (p[j].z() > max_z_m) continue;
    double rise = 0;
    for (std::size_t k = j + 1; k < n && f.t_s[k] - f.t_s[j] < 0.1; ++k) {
      rise = std::max(rise, p[k].z() - p[j].z());
    }
    if (rise < 0.02) continue;
    out.has_bounce = true;
    out.first_after = j;
    out.t_bounce_s = f.t_s[j];
    return out;
  }
  return out;
}

std::size_t usableEnd(const io::MeasuredFlight& f, const BounceSplit& split, double jump_mps) {
  const std::size_t n = f.t_s.size();
  std::optional<Vec3> prev_v;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double dt = f.t_s[k + 1] - f.t_s[k];
    if (dt < 0.002) continue;  // duplicate or jittered time stamps
    const Vec3 v = (f.p_m[k + 1] - f.p_m[k]) / dt;
    const bool near_bounce =
        split.has_bounce && k + 2 >= split.first_after && k <= split.first_after + 1;
    if (prev_v && !near_bounce && (v - *prev_v).norm() > jump_mps) return k + 1;
    prev_v = v;
  }
  return n;
}

namespace {

constexpr int kGlobals = 12;

void unpack(const double* g, GlobalConstants& c) {
  c.k_drag_per_m = g[0];
  c.k_magnus = g[1];
  c.restitution = g[2];
  c.friction = g[3];
  c.z_offset_m = g[4];
  c.spin_rotation = Vec3(g[5], g[6], g[7]);
  c.time_scale = g[8];
  c.tilt_x_rad = g[9];
  c.tilt_y_rad = g[10];
  c.spin_scale = g[11];
}
void pack(const GlobalConstants& c, double* g) {
  g[0] = c.k_drag_per_m;
  g[1] = c.k_magnus;
  g[2] = c.restitution;
  g[3] = c.friction;
  g[4] = c.z_offset_m;
  g[5] = c.spin_rotation.x();
  g[6] = c.spin_rotation.y();
  g[7] = c.spin_rotation.z();
  g[8] = c.time_scale;
  g[9] = c.tilt_x_rad;
  g[10] = c.tilt_y_rad;
  g[11] = c.spin_scale;
}

/// Numerical differentiation probes a little beyond the bounds: keep the model valid there.
void clampToPhysical(GlobalConstants& c) {
  c.k_drag_per_m = std::max(0.0, c.k_drag_per_m);
  c.restitution = std::clamp(c.restitution, 0.0, 1.0);
  c.friction = std::max(0.0, c.friction);
}

PropagatorOptions tableOnly() {
  PropagatorOptions o;
  o.contacts = maskOf(ContactType::Table);
  o.rest_speed_mps = 0.0;
  return o;
}

/// Residuals of one flight: predicted minus measured positions at the selected samples.
struct FlightCost {
  const io::MeasuredFlight* flight;
  std::vector<std::size_t> samples;  // increasing
  SpinConvention convention;
  const Environment* base;

  bool operator()(double const* const* params, double* residual) const {
    return evaluate(params[0], params[1], residual);
  }

  bool evaluate(const double* x0, const double* g, double* residual) const {
    GlobalConstants c;
    unpack(g, c);
    clampToPhysical(c);
    const Propagator prop(withConstants(*base, c), tableOnly());
    const Vec3 v0(x0[3], x0[4], x0[5]);
    BallState s{Vec3(x0[0], x0[1], x0[2]), v0, c.spinInWorld(convention, flight->spin_radps, v0)};
    const double t_first = flight->t_s.front();
    double t = 0.0;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const std::size_t j = samples[k];
      const double tj = c.time_scale * (flight->t_s[j] - t_first);
      if (tj > t) {
        const auto r = prop.propagate(s, t, tj);
        s = r.state;
        t = tj;
      }
      const Vec3 e = s.p_m - c.toWorld(flight->p_m[j]);
      residual[3 * k + 0] = e.x();
      residual[3 * k + 1] = e.y();
      residual[3 * k + 2] = e.z();
    }
    return true;
  }
};

/// The same residuals with the flight's spin as a third parameter block.
struct FreeSpinCost {
  FlightCost inner;
  bool operator()(double const* const* params, double* residual) const {
    io::MeasuredFlight const* f = inner.flight;
    (void)f;
    GlobalConstants c;
    unpack(params[1], c);
    clampToPhysical(c);
    const Propagator prop(withConstants(*inner.base, c), tableOnly());
    const double* x0 = params[0];
    const double* w = params[2];
    BallState s{Vec3(x0[0], x0[1], x0[2]), Vec3(x0[3], x0[4], x0[5]), Vec3(w[0], w[1], w[2])};
    const double t_first = inner.flight->t_s.front();
    double t = 0.0;
    for (std::size_t k = 0; k < inner.samples.size(); ++k) {
      const std::size_t j = inner.samples[k];
      const double tj = c.time_scale * (inner.flight->t_s[j] - t_first);
      if (tj > t) {
        s = prop.propagate(s, t, tj).state;
        t = tj;
      }
      const Vec3 e = s.p_m - c.toWorld(inner.flight->p_m[j]);
      residual[3 * k + 0] = e.x();
      residual[3 * k + 1] = e.y();
      residual[3 * k + 2] = e.z();
    }
    return true;
  }
};

/// Prior on a flight's spin: (w - w_measured) scaled so that one standard deviation of spin
/// weighs like one standard deviation of a position residual. The component along `along` (a unit
/// vector, or zero for none) has its own standard deviation `along_sigma_radps` (0: the same).
struct SpinPrior {
  Vec3 w0;
  double sigma_radps;
  double position_sigma_m;
  Vec3 along = Vec3::Zero();
  double along_sigma_radps = 0;
  template <typename T>
  bool operator()(const T* w, T* r) const {
    T d[3];
    for (int i = 0; i < 3; ++i) d[i] = w[i] - T(w0[i]);
    if (along_sigma_radps > 0 && along.squaredNorm() > 0) {
      // d + (sigma / sigma_along - 1) (d . a) a: the along part weighs as 1 / sigma_along.
      const T a = d[0] * T(along.x()) + d[1] * T(along.y()) + d[2] * T(along.z());
      const T extra = a * T(sigma_radps / along_sigma_radps - 1.0);
      for (int i = 0; i < 3; ++i) d[i] += extra * T(along[i]);
    }
    const T scale = T(position_sigma_m / sigma_radps);
    for (int i = 0; i < 3; ++i) r[i] = d[i] * scale;
    return true;
  }
};

/// The horizontal direction of a velocity (the direction of flight over the table), or zero.
Vec3 horizontalDirection(const Vec3& v) {
  const Vec3 h(v.x(), v.y(), 0.0);
  const double n = h.norm();
  return n > 1e-9 ? Vec3(h / n) : Vec3(Vec3::Zero());
}

/// The cost of a flight with its spin as a third parameter block (state, globals, spin).
ceres::CostFunction* makeFreeSpinCost(FreeSpinCost* cost) {
  auto* cf = new ceres::DynamicNumericDiffCostFunction<FreeSpinCost, ceres::CENTRAL>(
      cost, ceres::TAKE_OWNERSHIP);
  cf->AddParameterBlock(6);
  cf->AddParameterBlock(kGlobals);
  cf->AddParameterBlock(3);
  cf->SetNumResiduals(static_cast<int>(3 * cost->inner.samples.size()));
  return cf;
}

/// Adds a flight's residuals with its spin `w` as a parameter block, and the spin's prior.
void addFreeSpinFlight(ceres::Problem& problem, const io::MeasuredFlight& f,
                       std::vector<std::size_t> samples, SpinConvention convention,
                       const Environment& base, ceres::LossFunction* loss, double* x0, double* g,
                       double* w, const Vec3& w_prior, double sigma_radps, double along_sigma_radps,
                       double position_sigma_m) {
  problem.AddResidualBlock(
      makeFreeSpinCost(new FreeSpinCost{FlightCost{&f, std::move(samples), convention, &base}}),
      loss, x0, g, w);
  const Vec3 along = horizontalDirection(Vec3(x0[3], x0[4], x0[5]));
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SpinPrior, 3, 3>(new SpinPrior{
                               w_prior, sigma_radps, position_sigma_m, along, along_sigma_radps}),
                           nullptr, w);
}

ceres::CostFunction* makeCost(FlightCost* cost) {
  auto* cf = new ceres::DynamicNumericDiffCostFunction<FlightCost, ceres::CENTRAL>(
      cost, ceres::TAKE_OWNERSHIP);
  cf->AddParameterBlock(6);
  cf->AddParameterBlock(kGlobals);
  cf->SetNumResiduals(static_cast<int>(3 * cost->samples.size()));
  return cf;
}

/// Initial guess of a flight's state at its first sample: position from the sample, velocity
/// from a quadratic fit over the first few samples.
std::array<double, 6> initialGuess(const io::MeasuredFlight& f, std::size_t n_pre,
                                   const GlobalConstants& g) {
  const std::size_t m = std::max<std::size_t>(3, std::min<std::size_t>(6, n_pre));
  Eigen::MatrixXd A(static_cast<Eigen::Index>(m), 3);
  Eigen::MatrixXd B(static_cast<Eigen::Index>(m), 3);
  for (std::size_t i = 0; i < m; ++i) {
    const double dt = f.t_s[i] - f.t_s[0];
    A.row(Eigen::Index(i)) << 1.0, dt, dt * dt;
    B.row(Eigen::Index(i)) = f.p_m[i].transpose();
  }
  const Eigen::MatrixXd C = A.colPivHouseholderQr().solve(B);
  const Vec3 p0 = g.toWorld(C.row(0).transpose());
  const Vec3 v0 = g.toWorld(C.row(1).transpose()) - g.toWorld(Vec3::Zero());
  return {
      p0.x(), p0.y(), p0.z(), v0.x() / g.time_scale, v0.y() / g.time_scale, v0.z() / g.time_scale};
}

void setGlobalBounds(ceres::Problem& problem, double* g) {
  problem.SetParameterLowerBound(g, 0, 0.0);
  problem.SetParameterUpperBound(g, 0, 0.5);
  problem.SetParameterLowerBound(g, 1, -0.05);
  problem.SetParameterUpperBound(g, 1, 0.05);
  problem.SetParameterLowerBound(g, 2, 0.3);
  problem.SetParameterUpperBound(g, 2, 1.0);
  problem.SetParameterLowerBound(g, 3, 0.0);
  problem.SetParameterUpperBound(g, 3, 1.5);
  problem.SetParameterLowerBound(g, 4, -0.2);
  problem.SetParameterUpperBound(g, 4, 0.2);
  problem.SetParameterLowerBound(g, 8, 0.8);
  problem.SetParameterUpperBound(g, 8, 1.2);
  problem.SetParameterLowerBound(g, 11, 0.2);
  problem.SetParameterUpperBound(g, 11, 2.0);
  for (int i : {9, 10}) {
    problem.SetParameterLowerBound(g, i, -0.2);
    problem.SetParameterUpperBound(g, i, 0.2);
  }
}

/// The usable parts of a flight: [0, pre) before the bounce, [pre, post_end) after it.
struct Parts {
  bool has_bounce = false;
  std::size_t pre = 0;
  std::size_t post_end = 0;
  double t_bounce_s = 0;
};
Parts partsOf(const io::MeasuredFlight& f, double post_window_s) {
  const BounceSplit split = findBounce(f);
  const std::size_t end = usableEnd(f, split);
  Parts parts;
  parts.has_bounce = split.has_bounce && split.first_after < end;
  parts.pre = parts.has_bounce ? split.first_after : end;
  parts.post_end = parts.pre;
  parts.t_bounce_s = split.t_bounce_s;
  if (parts.has_bounce) {
    while (parts.post_end < end && f.t_s[parts.post_end] - split.t_bounce_s <= post_window_s) {
      ++parts.post_end;
    }
  }
  return parts;
}

double rms(const std::vector<Vec3>& pred, const io::MeasuredFlight& f, std::size_t from,
           std::size_t to) {
  double sum = 0;
  for (std::size_t j = from; j < to; ++j) sum += (pred[j] - f.p_m[j]).squaredNorm();
  return to > from ? std::sqrt(sum / double(to - from)) : 0.0;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double mean(const std::vector<double>& v) {
  return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

}  // namespace

std::vector<Vec3> predictFlight(const io::MeasuredFlight& f, const Environment& base,
                                const GlobalConstants& g, const BallState& initial, double t0_s) {
  const Propagator prop(withConstants(base, g), tableOnly());
  std::vector<Vec3> out;
  out.reserve(f.t_s.size());
  BallState s = initial;
  double t = 0.0;
  for (std::size_t j = 0; j < f.t_s.size(); ++j) {
    const double tj = g.time_scale * (f.t_s[j] - t0_s);
    if (tj > t) {
      s = prop.propagate(s, t, tj).state;
      t = tj;
    }
    out.push_back(g.toData(s.p_m));
  }
  return out;
}

EvaluationSummary evaluateConstants(const std::vector<io::MeasuredFlight>& flights,
                                    const Environment& base, const GlobalConstants& g,
                                    SpinConvention convention, const CalibrationOptions& opt) {
  std::vector<FlightEvaluation> evaluated;
  for (const auto& f : flights) {
    const Parts parts = partsOf(f, opt.post_eval_window_s);
    const std::size_t n_pre = parts.pre;
    if (n_pre < 4) continue;  // too short to fit six unknowns robustly
    const auto x_start = initialGuess(f, n_pre, g);
    double gv[kGlobals];
    pack(g, gv);
    const Vec3 v_guess(x_start[3], x_start[4], x_start[5]);
    const Vec3 w_prior = g.spinInWorld(convention, f.spin_radps, v_guess);
    const bool fit_spin = opt.spin_prior_radps > 0 && convention != SpinConvention::Ignored;
    ceres::Solver::Options so;
    so.max_num_iterations = opt.max_iterations;
    so.linear_solver_type = ceres::DENSE_QR;
    so.logging_type = ceres::SILENT;
    // Fits the initial state (and the spin, started at w_start) on the pre-bounce samples;
    // returns the final cost.
    const auto fitFrom = [&](std::array<double, 6>& x0, std::array<double, 3>& w) {
      ceres::Problem problem;
      if (fit_spin) {
        // The spin is refined on the pre-bounce samples too, with the measured spin as a prior of
        // standard deviation spin_prior_radps (only pre-bounce data: no look at the bounce).
        std::vector<std::size_t> samples(n_pre);
        std::iota(samples.begin(), samples.end(), std::size_t{0});
        addFreeSpinFlight(problem, f, std::move(samples), convention, base, nullptr, x0.data(), gv,
                          w.data(), w_prior, opt.spin_prior_radps, opt.along_spin_prior_radps,
                          opt.position_sigma_m);
      } else {
        auto* cost = new FlightCost{&f, {}, convention, &base};
        for (std::size_t j = 0; j < n_pre; ++j) cost->samples.push_back(j);
        problem.AddResidualBlock(makeCost(cost), nullptr, x0.data(), gv);
      }
      problem.SetParameterBlockConstant(gv);
      ceres::Solver::Summary summary;
      if (fit_spin) {
        // The initial state first, with the spin held at its start.
        problem.SetParameterBlockConstant(w.data());
        ceres::Solve(so, &problem, &summary);
        problem.SetParameterBlockVariable(w.data());
      }
      ceres::Solve(so, &problem, &summary);
      return summary.final_cost;
    };
    auto x0 = x_start;
    std::array<double, 3> w{w_prior.x(), w_prior.y(), w_prior.z()};
    const double cost = fitFrom(x0, w);
    if (fit_spin && w_prior.squaredNorm() > 0) {
      // A second start without spin: a measured spin far off (some stored spins exceed 150 rps)
      // can leave the fit in a far minimum; the lower cost wins.
      auto x1 = x_start;
      std::array<double, 3> w1{0.0, 0.0, 0.0};
      if (fitFrom(x1, w1) < cost) {
        x0 = x1;
        w = w1;
      }
    }

    FlightEvaluation ev;
    ev.id = f.id;
    ev.samples = f.t_s.size();
    ev.pre_samples = n_pre;
    ev.has_bounce = parts.has_bounce;
    ev.t0_s = f.t_s.front();
    const Vec3 v0(x0[3], x0[4], x0[5]);
    ev.initial =
        BallState{Vec3(x0[0], x0[1], x0[2]), v0,
                  fit_spin ? Vec3(w[0], w[1], w[2]) : g.spinInWorld(convention, f.spin_radps, v0)};
    const auto pred = predictFlight(f, base, g, ev.initial, ev.t0_s);
    ev.rms_pre_m = rms(pred, f, 0, n_pre);
    if (parts.has_bounce) {
      ev.post_samples = parts.post_end - parts.pre;
      if (ev.post_samples > 0) {
        ev.rms_post_m = rms(pred, f, parts.pre, parts.post_end);
        Vec3 sq = Vec3::Zero(), total = Vec3::Zero();
        for (std::size_t j = parts.pre; j < parts.post_end; ++j) {
          const Vec3 d = g.toWorld(pred[j]) - g.toWorld(f.p_m[j]);
          sq += d.cwiseProduct(d);
          total += d;
        }
        ev.rms_post_axes_m = (sq / double(ev.post_samples)).cwiseSqrt();
        ev.mean_post_axes_m = total / double(ev.post_samples);
      }
    }
    evaluated.push_back(std::move(ev));
  }
  if (evaluated.empty()) throw Error("no flight long enough to evaluate");
  return summarise(std::move(evaluated));
}

EvaluationSummary summarise(std::vector<FlightEvaluation> flights) {
  EvaluationSummary sum;
  std::vector<double> pre, post;
  std::array<std::vector<double>, 3> post_axes;
  std::vector<double> post_without_y;
  for (const auto& ev : flights) {
    pre.push_back(ev.rms_pre_m);
    if (!ev.has_bounce || ev.post_samples == 0) continue;
    post.push_back(ev.rms_post_m);
    for (int a = 0; a < 3; ++a) post_axes[a].push_back(ev.rms_post_axes_m[a]);
    post_without_y.push_back(std::hypot(ev.rms_post_axes_m.x(), ev.rms_post_axes_m.z()));
    ++sum.flights_with_bounce;
  }
  sum.flights = std::move(flights);
  sum.median_pre_m = median(pre);
  sum.median_post_m = median(post);
  for (int a = 0; a < 3; ++a) sum.median_post_axes_m[a] = median(post_axes[a]);
  sum.median_post_without_y_m = median(post_without_y);
  sum.mean_pre_m = mean(pre);
  sum.mean_post_m = mean(post);
  return sum;
}

CalibrationResult calibrate(const std::vector<io::MeasuredFlight>& flights, const Environment& base,
                            const CalibrationOptions& opt) {
  if (flights.empty()) throw Error("calibration needs at least one flight");
  if (opt.conventions.empty()) throw Error("calibration needs at least one spin convention");
  if (opt.fit_flight_spins && (opt.fit_spin_rotation || opt.fit_spin_yaw)) {
    throw Error(
        "a rotation of the spin's frame can only be fitted with the measured spins held fixed in "
        "the fit (fit_flight_spins off)");
  }
  if (opt.fit_flight_spins && !(opt.fit_spin_prior_radps > 0)) {
    throw Error("fit_flight_spins needs a positive fit_spin_prior_radps");
  }
  CalibrationResult result;
  const GlobalConstants start = textbookConstants();
  result.textbook = evaluateConstants(flights, base, start, SpinConvention::AsGiven, opt);
  double best_cost = std::numeric_limits<double>::infinity();
  for (const SpinConvention conv : opt.conventions) {
    if (opt.verbose) std::fprintf(stderr, "physics fit: spin convention %s ...\n", toString(conv));
    double g[kGlobals];
    pack(start, g);
    std::vector<std::array<double, 6>> x0s;
    x0s.reserve(flights.size());
    std::vector<std::array<double, 3>> spins;  // each flight's spin, when it is fitted
    spins.reserve(flights.size());
    const bool flight_spins = opt.fit_flight_spins && conv != SpinConvention::Ignored;
    ceres::Problem problem;
    bool any = false;
    for (const auto& f : flights) {
      const Parts parts = partsOf(f, opt.post_fit_window_s);
      const std::size_t n_pre = parts.pre;
      if (n_pre < 4) continue;
      x0s.push_back(initialGuess(f, n_pre, start));
      std::vector<std::size_t> samples(parts.post_end);
      std::iota(samples.begin(), samples.end(), std::size_t{0});
      if (flight_spins) {
        // The flight's spin is a parameter, with the measured spin (under the convention) as a
        // prior: the bounce and the flight's curvature together pin it and k_m.
        double* x0 = x0s.back().data();
        const Vec3 w_prior = start.spinInWorld(conv, f.spin_radps, Vec3(x0[3], x0[4], x0[5]));
        spins.push_back({w_prior.x(), w_prior.y(), w_prior.z()});
        addFreeSpinFlight(problem, f, std::move(samples), conv, base,
                          new ceres::HuberLoss(opt.huber_m), x0, g, spins.back().data(), w_prior,
                          opt.fit_spin_prior_radps, opt.along_spin_prior_radps,
                          opt.position_sigma_m);
      } else {
        auto* cost = new FlightCost{&f, std::move(samples), conv, &base};
        problem.AddResidualBlock(makeCost(cost), new ceres::HuberLoss(opt.huber_m),
                                 x0s.back().data(), g);
      }
      any = true;
    }
    if (!any) throw Error("no flight long enough to calibrate on");
    setGlobalBounds(problem, g);
    std::vector<int> fixed;
    const auto fix = [&fixed](int from, int to) {
      for (int i = from; i <= to; ++i) fixed.push_back(i);
    };
    if (conv == SpinConvention::Ignored || flight_spins ||
        (!opt.fit_spin_rotation && !opt.fit_spin_yaw)) {
      fix(5, 7);
    } else if (!opt.fit_spin_rotation) {
      fix(5, 6);  // the yaw alone: a rotation about the vertical axis
    }
    if (!opt.fit_time_scale) fix(8, 8);
    if (!opt.fit_tilt) fix(9, 10);
    if (!opt.fit_spin_scale || conv == SpinConvention::Ignored || flight_spins) fix(11, 11);
    if (!fixed.empty()) problem.SetManifold(g, new ceres::SubsetManifold(kGlobals, fixed));
    ceres::Solver::Options so;
    so.max_num_iterations = opt.max_iterations;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.num_threads = std::max(1, opt.threads);
    so.logging_type = ceres::SILENT;
    so.function_tolerance = 1e-9;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    ConventionResult cr;
    cr.convention = conv;
    unpack(g, cr.constants);
    cr.final_cost = summary.final_cost;
    cr.iterations = static_cast<int>(summary.iterations.size());
    cr.evaluation = evaluateConstants(flights, base, cr.constants, conv, opt);
    if (opt.verbose) {
      std::fprintf(stderr,
                   "  cost %.6g  k_d %.4f  k_m %.5f  e %.4f  mu %.4f  z_off %.4f  median pre %.1f "
                   "mm  post %.1f mm\n",
                   cr.final_cost, g[0], g[1], g[2], g[3], g[4], 1e3 * cr.evaluation.median_pre_m,
                   1e3 * cr.evaluation.median_post_m);
    }
    const bool eligible = conv != SpinConvention::Ignored || opt.conventions.size() == 1;
    if (eligible && cr.evaluation.median_post_m < best_cost) {
      best_cost = cr.evaluation.median_post_m;
      result.best = result.candidates.size();
    }
    result.candidates.push_back(std::move(cr));
  }
  return result;
}

CrossValidation crossValidate(const std::vector<io::MeasuredFlight>& flights,
                              const Environment& base, const CalibrationOptions& opt, int folds) {
  if (folds < 2) throw Error("cross-validation needs at least 2 folds");
  if (flights.size() < std::size_t(folds)) {
    throw Error("cross-validation needs at least as many flights as folds (" +
                std::to_string(flights.size()) + " flights, " + std::to_string(folds) + " folds)");
  }
  CalibrationOptions fold_opt = opt;
  fold_opt.verbose = false;
  CrossValidation cv;
  std::vector<FlightEvaluation> held_out;
  for (int k = 0; k < folds; ++k) {
    std::vector<io::MeasuredFlight> fit, held;
    for (std::size_t i = 0; i < flights.size(); ++i) {
      (int(i % std::size_t(folds)) == k ? held : fit).push_back(flights[i]);
    }
    if (opt.verbose) {
      std::fprintf(stderr, "physics fit: cross-validation fold %d of %d (%zu flights held out)\n",
                   k + 1, folds, held.size());
    }
    const CalibrationResult r = calibrate(fit, base, fold_opt);
    const ConventionResult& best = r.bestResult();
    cv.fold_constants.push_back(best.constants);
    cv.fold_conventions.push_back(best.convention);
    EvaluationSummary e = evaluateConstants(held, base, best.constants, best.convention, opt);
    for (auto& f : e.flights) held_out.push_back(std::move(f));
  }
  cv.held_out = summarise(std::move(held_out));
  return cv;
}

SpinDiagnostic diagnoseSpin(const std::vector<io::MeasuredFlight>& flights, const Environment& base,
                            const GlobalConstants& g, const CalibrationOptions& opt) {
  SpinDiagnostic d;
  std::vector<double> post;
  for (const auto& f : flights) {
    const Parts parts = partsOf(f, opt.post_fit_window_s);
    if (!parts.has_bounce || parts.pre < 6 || parts.post_end - parts.pre < 6) continue;
    auto* cost = new FreeSpinCost{FlightCost{&f, {}, SpinConvention::AsGiven, &base}};
    for (std::size_t j = 0; j < parts.post_end; ++j) cost->inner.samples.push_back(j);
    auto x0 = initialGuess(f, parts.pre, g);
    std::array<double, 3> w{0, 0, 0};
    double gv[kGlobals];
    pack(g, gv);
    ceres::Problem problem;
    problem.AddResidualBlock(makeFreeSpinCost(cost), new ceres::HuberLoss(opt.huber_m), x0.data(),
                             gv, w.data());
    problem.SetParameterBlockConstant(gv);
    for (int i = 0; i < 3; ++i) {
      problem.SetParameterLowerBound(w.data(), i, -1500.0);
      problem.SetParameterUpperBound(w.data(), i, 1500.0);
    }
    ceres::Solver::Options so;
    so.max_num_iterations = opt.max_iterations;
    so.linear_solver_type = ceres::DENSE_QR;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    const Vec3 w_fit(w[0], w[1], w[2]);
    d.ids.push_back(f.id);
    d.measured_radps.push_back(f.spin_radps);
    d.fitted_radps.push_back(w_fit);
    // Post-bounce RMS over the evaluation window with this spin.
    GlobalConstants gs = g;
    const BallState init{Vec3(x0[0], x0[1], x0[2]), Vec3(x0[3], x0[4], x0[5]), w_fit};
    const auto pred = predictFlight(f, base, gs, init, f.t_s.front());
    const Parts eval = partsOf(f, opt.post_eval_window_s);
    post.push_back(rms(pred, f, eval.pre, eval.post_end));
  }
  if (d.ids.size() < 3) throw Error("spin diagnostic needs at least 3 flights with a bounce");
  Mat3 cross = Mat3::Zero(), auto_m = Mat3::Zero();
  for (std::size_t i = 0; i < d.ids.size(); ++i) {
    cross += d.fitted_radps[i] * d.measured_radps[i].transpose();
    auto_m += d.measured_radps[i] * d.measured_radps[i].transpose();
  }
  d.map = cross * auto_m.inverse();
  Eigen::JacobiSVD<Mat3> svd(d.map, Eigen::ComputeFullU | Eigen::ComputeFullV);
  d.rotation = svd.matrixU() * svd.matrixV().transpose();
  d.stretch = svd.matrixV() * svd.singularValues().asDiagonal() * svd.matrixV().transpose();
  std::vector<double> angles;
  for (std::size_t i = 0; i < d.ids.size(); ++i) {
    const Vec3 a = d.fitted_radps[i];
    const Vec3 b = d.rotation * d.measured_radps[i];
    if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
    angles.push_back(std::acos(std::clamp(a.dot(b) / (a.norm() * b.norm()), -1.0, 1.0)) * 180 /
                     kPi);
  }
  d.median_post_m = median(post);
  d.median_angle_deg = median(angles);
  return d;
}

}  // namespace rallies::physics
