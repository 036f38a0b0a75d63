#include "rallies/track/ekf.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace rallies::track {

Vec9 toVector(const physics::BallState& s) {
  Vec9 x;
  x << s.p_m, s.v_mps, s.w_radps;
  return x;
}

physics::BallState toState(const Vec9& x) {
  physics::BallState s;
  s.p_m = x.segment<3>(0);
  s.v_mps = x.segment<3>(3);
  s.w_radps = x.segment<3>(6);
  return s;
}

const char* toString(UpdateResult r) {
  switch (r) {
    case UpdateResult::Accepted:
      return "accepted";
    case UpdateResult::Gated:
      return "gated";
    case UpdateResult::NotInitialised:
      return "not_initialised";
    case UpdateResult::BadInput:
      return "bad_input";
  }
  return "?";
}

Mat9 transitionJacobian(const physics::Propagator& prop, const physics::BallState& s, double t0,
                        double t1, const EkfConfig& c) {
  Mat9 F;
  const Vec9 x0 = toVector(s);
  for (int j = 0; j < 9; ++j) {
    const double h = j < 3 ? c.eps_p_m : j < 6 ? c.eps_v_mps : c.eps_w_radps;
    Vec9 xp = x0;
    Vec9 xm = x0;
    xp(j) += h;
    xm(j) -= h;
    const Vec9 fp = toVector(prop.propagate(toState(xp), t0, t1).state);
    const Vec9 fm = toVector(prop.propagate(toState(xm), t0, t1).state);
    F.col(j) = (fp - fm) / (2 * h);
  }
  return F;
}

BallEkf::BallEkf(physics::Environment env, EkfConfig config)
    : prop_(std::move(env), config.propagator), config_(config) {}

void BallEkf::initialise(const BallEstimate& e) {
  est_ = e;
  initialised_ = true;
}

void BallEkf::predict(double t_s) {
  if (!initialised_ || t_s <= est_.t_s) return;
  const double dt = t_s - est_.t_s;
  const Mat9 F = transitionJacobian(prop_, est_.state, est_.t_s, t_s, config_);
  est_.state = prop_.propagate(est_.state, est_.t_s, t_s).state;
  Mat9 Q = Mat9::Zero();
  const double qa = config_.accel_noise_m2ps3;
  Q.block<3, 3>(0, 0).diagonal().setConstant(qa * dt * dt * dt / 3.0);
  Q.block<3, 3>(0, 3).diagonal().setConstant(qa * dt * dt / 2.0);
  Q.block<3, 3>(3, 0).diagonal().setConstant(qa * dt * dt / 2.0);
  Q.block<3, 3>(3, 3).diagonal().setConstant(qa * dt);
  Q.block<3, 3>(6, 6).diagonal().setConstant(config_.spin_noise_rad2ps3 * dt);
  est_.cov = F * est_.cov * F.transpose() + Q;
  est_.cov = 0.5 * (est_.cov + est_.cov.transpose());
  est_.t_s = t_s;
}

UpdateResult BallEkf::update(double t_s, int block, const Vec3& z, const Mat3& R) {
  if (!initialised_) return UpdateResult::NotInitialised;
  if (!z.allFinite() || !R.allFinite() || !std::isfinite(t_s)) return UpdateResult::BadInput;
  if (t_s < est_.t_s - 1e-9) return UpdateResult::BadInput;  // the filter cannot go back
  // A covariance must be symmetric (the Cholesky test reads one triangle only) and positive
  // definite.
  if ((R - R.transpose()).cwiseAbs().maxCoeff() > 1e-9 * R.cwiseAbs().maxCoeff())
    return UpdateResult::BadInput;
  const Eigen::LLT<Mat3> llt_r(R);
  if (llt_r.info() != Eigen::Success) return UpdateResult::BadInput;
  predict(t_s);
  const Vec9 x = toVector(est_.state);
  const Vec3 y = z - x.segment<3>(3 * block);
  const Mat3 S = est_.cov.block<3, 3>(3 * block, 3 * block) + R;
  const Eigen::LLT<Mat3> llt(S);
  if (llt.info() != Eigen::Success) return UpdateResult::BadInput;
  last_d2_ = y.dot(llt.solve(y));
  if (last_d2_ > config_.gate_chi2) return UpdateResult::Gated;
  // K = P H^T S^-1 with H selecting the block.
  const Eigen::Matrix<double, 9, 3> PHt = est_.cov.middleCols<3>(3 * block);
  const Eigen::Matrix<double, 9, 3> K = llt.solve(PHt.transpose()).transpose();
  est_.state = toState(x + K * y);
  // Joseph form keeps the covariance symmetric positive definite.
  Eigen::Matrix<double, 3, 9> H = Eigen::Matrix<double, 3, 9>::Zero();
  H.middleCols<3>(3 * block) = Mat3::Identity();
  const Mat9 IKH = Mat9::Identity() - K * H;
  est_.cov = IKH * est_.cov * IKH.transpose() + K * R * K.transpose();
  return UpdateResult::Accepted;
}

UpdateResult BallEkf::updatePosition(double t_s, const Vec3& p, const Mat3& R) {
  return update(t_s, 0, p, R);
}
UpdateResult BallEkf::updateVelocity(double t_s, const Vec3& v, const Mat3& R) {
  return update(t_s, 1, v, R);
}
UpdateResult BallEkf::updateSpin(double t_s, const Vec3& w, const Mat3& R) {
  return update(t_s, 2, w, R);
}

}  // namespace rallies::track
