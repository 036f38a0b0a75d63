#include "rallies/track/init.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::track {

namespace {

// Residuals of all measurements for a state at t0: whitened position (and velocity) errors, then
// the spin prior.
struct FitCost {
  const physics::Propagator* prop;
  const std::vector<Measurement>* m;
  std::vector<Mat3> wp;  // whitening: L^-1 of each covariance
  std::vector<Mat3> wv;
  std::vector<Mat3> ww;
  double spin_sigma;
  bool operator()(const double* const* params, double* residuals) const {
    const Vec9 x = Eigen::Map<const Vec9>(params[0]);
    physics::BallState s = toState(x);
    double t = m->front().t_s;
    std::size_t r = 0;
    for (std::size_t i = 0; i < m->size(); ++i) {
      const auto& mi = (*m)[i];
      if (mi.t_s > t) {
        s = prop->propagate(s, t, mi.t_s).state;
        t = mi.t_s;
      }
      const Vec3 ep = wp[i] * (s.p_m - mi.p_m);
      for (int k = 0; k < 3; ++k) residuals[r++] = ep(k);
      if (mi.v_mps) {
        const Vec3 ev = wv[i] * (s.v_mps - *mi.v_mps);
        for (int k = 0; k < 3; ++k) residuals[r++] = ev(k);
      }
      if (mi.w_radps) {
        const Vec3 ew = ww[i] * (s.w_radps - *mi.w_radps);
        for (int k = 0; k < 3; ++k) residuals[r++] = ew(k);
      }
    }
    for (int k = 0; k < 3; ++k) residuals[r++] = x(6 + k) / spin_sigma;
    // A state whose flight is not finite (a step far off, an impossible speed) is one the solver
    // must not take: false rejects it, where non-finite residuals would be reported and passed to
    // the covariance's linear algebra.
    for (std::size_t i = 0; i < r; ++i)
      if (!std::isfinite(residuals[i])) return false;
    return true;
  }
};

Mat3 whitening(const Mat3& cov) {
  const Eigen::LLT<Mat3> llt(cov);
  if (llt.info() != Eigen::Success)
    throw Error("initialisation: a covariance is not positive definite");
  return Mat3(llt.matrixL()).inverse();
}

}  // namespace

InitResult fitInitialState(const physics::Propagator& prop, const std::vector<Measurement>& m,
                           const InitConfig& cfg) {
  if (m.size() < 2) throw Error("initialisation needs at least 2 measurements");
  for (std::size_t i = 1; i < m.size(); ++i)
    if (m[i].t_s <= m[i - 1].t_s) throw Error("initialisation: measurement times must increase");
  for (const auto& mi : m)
    if (!std::isfinite(mi.t_s) || !mi.p_m.allFinite() || !mi.cov_p_m2.allFinite() ||
        (mi.v_mps && !mi.v_mps->allFinite()) || (mi.w_radps && !mi.w_radps->allFinite()))
      throw Error("initialisation: a measurement that is not finite");
  auto* cost = new FitCost{&prop, &m, {}, {}, {}, cfg.spin_prior_radps};
  int n_res = 3;
  for (const auto& mi : m) {
    cost->wp.push_back(whitening(mi.cov_p_m2));
    cost->wv.push_back(mi.v_mps ? whitening(mi.cov_v_m2ps2) : Mat3::Identity());
    cost->ww.push_back(mi.w_radps ? whitening(mi.cov_w_rad2ps2) : Mat3::Identity());
    n_res += 3 + (mi.v_mps ? 3 : 0) + (mi.w_radps ? 3 : 0);
  }
  // Start: finite differences of the first and last positions, gravity corrected, no spin.
  const double T = m.back().t_s - m.front().t_s;
  Vec3 v0 = (m.back().p_m - m.front().p_m) / T;
  v0.z() += 0.5 * prop.environment().flight.gravity_mps2 * T;
  if (m.front().v_mps) v0 = *m.front().v_mps;
  Vec9 x;
  x << m.front().p_m, v0, Vec3::Zero();
  ceres::Problem problem;
  auto* cf = new ceres::DynamicNumericDiffCostFunction<FitCost, ceres::CENTRAL>(cost);
  cf->AddParameterBlock(9);
  cf->SetNumResiduals(n_res);
  problem.AddResidualBlock(cf, nullptr, x.data());
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = cfg.max_iterations;
  opt.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);

  InitResult out;
  out.iterations = int(summary.iterations.size());
  out.ok = summary.IsSolutionUsable();
  out.estimate.t_s = m.front().t_s;
  out.estimate.state = toState(x);
  // Covariance (J^T J)^-1 of the whitened problem.
  // No covariance of a failed fit (its values need not be finite, and the covariance's sparse
  // linear algebra prints its errors on non-finite ones to the standard output).
  ceres::Covariance::Options copt;
  ceres::Covariance covariance(copt);
  std::vector<std::pair<const double*, const double*>> blocks{{x.data(), x.data()}};
  Mat9 cov = Mat9::Identity();
  if (out.ok && x.allFinite() && covariance.Compute(blocks, &problem)) {
    Eigen::Matrix<double, 9, 9, Eigen::RowMajor> c;
    covariance.GetCovarianceBlock(x.data(), x.data(), c.data());
    cov = c;
  } else {
    out.ok = false;
  }
  out.estimate.cov = 0.5 * (cov + cov.transpose());
  // Position residual RMS.
  physics::BallState s = out.estimate.state;
  double t = m.front().t_s;
  double sum2 = 0;
  for (const auto& mi : m) {
    if (mi.t_s > t) {
      s = prop.propagate(s, t, mi.t_s).state;
      t = mi.t_s;
    }
    sum2 += (s.p_m - mi.p_m).squaredNorm();
  }
  out.rms_m = std::sqrt(sum2 / double(m.size()));
  double var = 0;
  for (const auto& mi : m) var += mi.cov_p_m2.trace() / 3.0;
  const double sigma_m = std::sqrt(var / double(m.size()));
  if (!(out.rms_m <= cfg.max_rms_sigmas * sigma_m)) out.ok = false;
  return out;
}

InitResult initialiseFilter(BallEkf& ekf, const std::vector<Measurement>& m,
                            const InitConfig& cfg) {
  InitResult r = fitInitialState(ekf.propagator(), m, cfg);
  if (!r.ok) return r;
  // Start from the fitted state with the prior's uncertainty only (not the fit's), then replay:
  // the filter's covariance then reflects the measurements once, not twice.
  BallEstimate start = r.estimate;
  start.cov = Mat9::Zero();
  start.cov.block<3, 3>(0, 0) = m.front().cov_p_m2 * 4.0;
  start.cov.block<3, 3>(3, 3) = Mat3::Identity() * 4.0;  // (2 m/s)^2
  start.cov.block<3, 3>(6, 6) = Mat3::Identity() * cfg.spin_prior_radps * cfg.spin_prior_radps;
  ekf.initialise(start);
  for (const auto& mi : m) {
    (void)ekf.updatePosition(mi.t_s, mi.p_m, mi.cov_p_m2);
    if (mi.v_mps) (void)ekf.updateVelocity(mi.t_s, *mi.v_mps, mi.cov_v_m2ps2);
    if (mi.w_radps) (void)ekf.updateSpin(mi.t_s, *mi.w_radps, mi.cov_w_rad2ps2);
  }
  return r;
}

}  // namespace rallies::track
