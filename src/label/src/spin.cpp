#include "rallies/label/spin.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "rallies/core/error.hpp"

namespace rallies::label {

namespace {
constexpr double kDeg = kPi / 180.0;

double angleOf(const Mat3& R) {
  return std::acos(std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0));
}
double angleBetween(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}
}  // namespace

void validate(const SpinConfig& c) {
  validate(c.dots);
  const auto need = [](bool ok, const char* what) {
    if (!ok) throw Error(std::string("spin: ") + what);
  };
  need(c.hash_bin_rad > 0 && c.hash_bin_rad <= 10 * kDeg, "hash_bin_deg must lie in (0, 10]");
  need(c.pair_tolerance_rad > 0 && c.pair_tolerance_rad <= 20 * kDeg,
       "pair_tolerance_deg must lie in (0, 20]");
  need(c.inlier_rad > 0 && c.inlier_rad <= 20 * kDeg, "inlier_deg must lie in (0, 20]");
  need(c.min_inliers >= 3, "min_inliers must be at least 3");
  need(c.min_orientations >= 3, "min_orientations must be at least 3");
  need(c.max_spin_rps > 0 && c.max_spin_rps <= 1000, "max_spin_rps must lie in (0, 1000]");
  need(c.outlier_rad > 0 && c.outlier_rad <= 90 * kDeg, "outlier_deg must lie in (0, 90]");
  need(c.magnus_margin_mps2 >= 0, "magnus_margin_mps2 must not be negative");
  need(c.magnus_ratio >= 1, "magnus_ratio must be at least 1");
  need(c.pool_tolerance_us >= 0, "pool_tolerance_us must not be negative");
}

const char* toString(SpinStatus s) {
  switch (s) {
    case SpinStatus::Ok:
      return "ok";
    case SpinStatus::Ambiguous:
      return "ambiguous";
    case SpinStatus::TooFew:
      return "too_few";
  }
  return "?";
}

Vec3 rotationLog(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  double angle = aa.angle();
  Vec3 axis = aa.axis();
  if (angle > kPi) {
    angle = 2 * kPi - angle;
    axis = -axis;
  }
  return axis * angle;
}

Mat3 rotationExp(const Vec3& phi) {
  const double a = phi.norm();
  if (a < 1e-15) return Mat3::Identity();
  return Eigen::AngleAxisd(a, phi / a).toRotationMatrix();
}

std::vector<Vec3> dotDirections(const CameraModel& cam, std::span<const Vec2> dots_px,
                                const Vec2& ball_centre_px, const Vec3& ball_centre_m,
                                double radius_m) {
  // The centre: on the ray through the detected centre, at the fitted centre's depth.
  const Ray rc = unproject(cam, ball_centre_px);
  const Vec3 c = rc.origin_m + rc.direction * rc.direction.dot(ball_centre_m - rc.origin_m);
  std::vector<Vec3> out;
  out.reserve(dots_px.size());
  for (const Vec2& px : dots_px) {
    const Ray r = unproject(cam, px);
    const Vec3 oc = r.origin_m - c;
    const double b = r.direction.dot(oc);
    const double disc = b * b - (oc.squaredNorm() - radius_m * radius_m);
    const double s = disc >= 0 ? -b - std::sqrt(disc) : -b;  // near side, or the closest point
    out.push_back((r.origin_m + s * r.direction - c).normalized());
  }
  return out;
}

Mat3 kabsch(std::span<const Vec3> body, std::span<const Vec3> world,
            std::span<const double> weights) {
  if (body.size() != world.size() || body.size() < 2)
    throw Error("kabsch: need at least two pairs of equal counts");
  if (!weights.empty() && weights.size() != body.size()) throw Error("kabsch: one weight per pair");
  Mat3 H = Mat3::Zero();
  for (std::size_t i = 0; i < body.size(); ++i)
    H += (weights.empty() ? 1.0 : weights[i]) * body[i] * world[i].transpose();
  const Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  Mat3 D = Mat3::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return V * D * U.transpose();
}

DotPatternMatcher::DotPatternMatcher(std::vector<Vec3> pattern, const SpinConfig& config)
    : pattern_(std::move(pattern)), config_(config) {
  validate(config_);
  if (pattern_.size() < 3) throw Error("dot pattern: need at least 3 dots");
  for (auto& p : pattern_) {
    if (p.norm() < 1e-9) throw Error("dot pattern: a dot direction is zero");
    p.normalize();
  }
  bins_.assign(std::size_t(std::ceil(kPi / config_.hash_bin_rad)) + 1, {});
  for (std::size_t a = 0; a < pattern_.size(); ++a)
    for (std::size_t b = a + 1; b < pattern_.size(); ++b) {
      const double ang = angleBetween(pattern_[a], pattern_[b]);
      bins_[std::size_t(ang / config_.hash_bin_rad)].push_back({int(a), int(b)});
    }
}

OrientationEstimate DotPatternMatcher::match(std::span<const Vec3> observed) const {
  OrientationEstimate best;
  best.observed = int(observed.size());
  if (int(observed.size()) < config_.min_inliers) return best;
  const std::size_t n = observed.size();
  const double cos_in = std::cos(config_.inlier_rad);

  // Inliers of a rotation: observed dots with a rotated pattern dot within the tolerance.
  const auto score = [&](const Mat3& R, std::vector<int>* match, double* sq) {
    int count = 0;
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 b = R.transpose() * observed[i];
      int arg = -1;
      double best_c = cos_in;
      for (std::size_t k = 0; k < pattern_.size(); ++k) {
        const double c = b.dot(pattern_[k]);
        if (c > best_c) {
          best_c = c;
          arg = int(k);
        }
      }
      if (match) (*match)[i] = arg;
      if (arg >= 0) {
        ++count;
        const double a = std::acos(std::min(1.0, best_c));
        s += a * a;
      }
    }
    if (sq) *sq = s;
    return count;
  };
  // The rotation taking (b1, b2) in the ball's frame to (w1, w2) in the world (TRIAD on the
  // bisector, which splits the angle error between the two).
  const auto triad = [](const Vec3& b1, const Vec3& b2, const Vec3& w1, const Vec3& w2) {
    const auto frame = [](const Vec3& x, const Vec3& y) {
      Mat3 F;
      const Vec3 e1 = (x + y).normalized();
      const Vec3 e2 = x.cross(y).normalized();
      F.col(0) = e1;
      F.col(1) = e2;
      F.col(2) = e1.cross(e2);
      return F;
    };
    return Mat3(frame(w1, w2) * frame(b1, b2).transpose());
  };

  struct Hypothesis {
    Mat3 R;
    int inliers;
    double sq;
  };
  std::vector<Hypothesis> hyps;
  const double tol = config_.pair_tolerance_rad;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double alpha = angleBetween(observed[i], observed[j]);
      if (alpha < 1e-3) continue;
      const auto lo = std::size_t(std::max(0.0, alpha - tol) / config_.hash_bin_rad);
      const auto hi = std::min(bins_.size() - 1, std::size_t((alpha + tol) / config_.hash_bin_rad));
      for (std::size_t bin = lo; bin <= hi; ++bin) {
        for (const auto& [a, b] : bins_[bin]) {
          const Vec3& pa = pattern_[std::size_t(a)];
          const Vec3& pb = pattern_[std::size_t(b)];
          if (std::abs(angleBetween(pa, pb) - alpha) > tol) continue;
          for (int flip = 0; flip < 2; ++flip) {
            const Mat3 R = flip ? triad(pb, pa, observed[i], observed[j])
                                : triad(pa, pb, observed[i], observed[j]);
            double sq = 0;
            const int c = score(R, nullptr, &sq);
            if (c >= 3) hyps.push_back({R, c, sq});
          }
        }
      }
    }
  }
  if (hyps.empty()) return best;
  const auto better = [](const Hypothesis& x, const Hypothesis& y) {
    return x.inliers != y.inliers ? x.inliers > y.inliers : x.sq < y.sq;
  };
  const Hypothesis top = *std::min_element(hyps.begin(), hyps.end(), better);

  // Refine on the inliers (Kabsch), twice: the refined rotation may explain one more dot.
  Mat3 R = top.R;
  std::vector<int> m(n, -1);
  int inliers = 0;
  double sq = 0;
  for (int round = 0; round < 2; ++round) {
    inliers = score(R, &m, &sq);
    std::vector<Vec3> bs, ws;
    for (std::size_t i = 0; i < n; ++i)
      if (m[i] >= 0) {
        bs.push_back(pattern_[std::size_t(m[i])]);
        ws.push_back(observed[i]);
      }
    if (bs.size() < 2) break;
    R = kabsch(bs, ws);
  }
  inliers = score(R, &m, &sq);
  best.world_from_ball = R;
  best.inliers = inliers;
  best.rms_rad = inliers ? std::sqrt(sq / inliers) : 0.0;
  for (const auto& h : hyps)
    if (angleOf(h.R.transpose() * R) > 20 * kDeg)
      best.runner_up_inliers = std::max(best.runner_up_inliers, h.inliers);
  best.ok = inliers >= config_.min_inliers && best.runner_up_inliers < inliers;
  return best;
}

namespace {

struct RotationFit {
  Vec3 w_radps = Vec3::Zero();
  Mat3 R0 = Mat3::Identity();
  std::vector<bool> used;
  int n_used = 0;
  double rms_rad = 0;
};

/// Residual rotation vectors of the model R(t) = exp([w] tau) R0 against the orientations.
Vec3 residual(const TimedOrientation& o, double tau_s, const Vec3& w, const Mat3& R0) {
  return rotationLog(o.world_from_ball * (rotationExp(w * tau_s) * R0).transpose());
}

/// Gauss-Newton on (w, R0) from a starting spin, numeric Jacobian; outliers dropped between
/// rounds.
RotationFit fitRotation(std::span<const TimedOrientation> o, const std::vector<double>& tau,
                        const Vec3& w_start, const Mat3& R_start, double outlier_rad) {
  RotationFit f;
  f.w_radps = w_start;
  f.R0 = R_start;
  f.used.assign(o.size(), true);
  const auto solve = [&] {
    for (int it = 0; it < 8; ++it) {
      Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
      for (std::size_t k = 0; k < o.size(); ++k) {
        if (!f.used[k]) continue;
        const Vec3 r = residual(o[k], tau[k], f.w_radps, f.R0);
        Eigen::Matrix<double, 3, 6> J;
        for (int p = 0; p < 6; ++p) {
          if (p < 3) {
            constexpr double hw = 1e-3;  // rad/s
            Vec3 w = f.w_radps;
            w[p] += hw;
            J.col(p) = (residual(o[k], tau[k], w, f.R0) - r) / hw;
          } else {
            constexpr double hr = 1e-6;  // rad
            Vec3 d = Vec3::Zero();
            d[p - 3] = hr;
            J.col(p) = (residual(o[k], tau[k], f.w_radps, rotationExp(d) * f.R0) - r) / hr;
          }
        }
        JtJ += J.transpose() * J;
        Jtr += J.transpose() * r;
      }
      const Eigen::Matrix<double, 6, 1> dx =
          -(JtJ + 1e-9 * Eigen::Matrix<double, 6, 6>::Identity()).ldlt().solve(Jtr);
      f.w_radps += dx.head<3>();
      f.R0 = rotationExp(dx.tail<3>()) * f.R0;
      if (dx.norm() < 1e-10) break;
    }
  };
  for (int round = 0; round < 3; ++round) {
    solve();
    bool changed = false;
    for (std::size_t k = 0; k < o.size(); ++k) {
      const bool in = residual(o[k], tau[k], f.w_radps, f.R0).norm() <= outlier_rad;
      if (in != f.used[k]) changed = true;
      f.used[k] = in;
    }
    if (!changed) break;
  }
  double sq = 0;
  f.n_used = 0;
  for (std::size_t k = 0; k < o.size(); ++k)
    if (f.used[k]) {
      sq += residual(o[k], tau[k], f.w_radps, f.R0).squaredNorm();
      ++f.n_used;
    }
  f.rms_rad = f.n_used ? std::sqrt(sq / f.n_used) : 0.0;
  return f;
}

}  // namespace

SpinEstimate regressSpin(std::span<const TimedOrientation> input, const SpinConfig& cfg,
                         const physics::FlightParams& flight, const FlightKinematics* kin) {
  validate(cfg);
  SpinEstimate est;
  est.orientations = int(input.size());
  if (int(input.size()) < cfg.min_orientations) return est;
  std::vector<TimedOrientation> o(input.begin(), input.end());
  std::sort(o.begin(), o.end(), [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
  std::vector<double> tau(o.size());
  for (std::size_t k = 0; k < o.size(); ++k) tau[k] = double(o[k].t_us - o.front().t_us) * 1e-6;

  // The shortest step between orientations, and the rotations over it.
  TimeUs step = std::numeric_limits<TimeUs>::max();
  for (std::size_t k = 1; k < o.size(); ++k)
    if (o[k].t_us > o[k - 1].t_us) step = std::min(step, o[k].t_us - o[k - 1].t_us);
  if (step == std::numeric_limits<TimeUs>::max()) return est;
  std::vector<Mat3> deltas;
  for (std::size_t k = 1; k < o.size(); ++k)
    if (std::llabs((o[k].t_us - o[k - 1].t_us) - step) <= step / 20)
      deltas.push_back(o[k].world_from_ball * o[k - 1].world_from_ball.transpose());
  if (deltas.empty()) return est;
  // The step rotation most others agree with (wrong identifications disagree), then its
  // consensus: the axis (up to sign, robust near half a turn) and the signed angle.
  std::size_t best_k = 0;
  int best_support = -1;
  for (std::size_t i = 0; i < deltas.size(); ++i) {
    int s = 0;
    for (const auto& d : deltas) s += angleOf(d * deltas[i].transpose()) < cfg.outlier_rad;
    if (s > best_support) {
      best_support = s;
      best_k = i;
    }
  }
  Mat3 M = Mat3::Zero();
  std::vector<Vec3> phis;
  for (const auto& d : deltas)
    if (angleOf(d * deltas[best_k].transpose()) < cfg.outlier_rad) {
      phis.push_back(rotationLog(d));
      M += phis.back() * phis.back().transpose();
    }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(M);
  Vec3 axis = eig.eigenvectors().col(2).normalized();
  if (phis.front().norm() > 1e-9 && phis.front().dot(axis) < 0 && phis.front().norm() < 0.9 * kPi)
    axis = -axis;
  double sx = 0, sy = 0;
  for (const auto& p : phis) {
    // Signed angle about the axis of a rotation about (nearly) that axis.
    const double a = p.norm();
    const double s = p.dot(axis) >= 0 ? a : -a;
    sx += std::cos(s);
    sy += std::sin(s);
  }
  const double theta = std::atan2(sy, sx);
  const double dt = double(step) * 1e-6;

  // Every alias up to the largest spin, fitted to all orientations.
  struct Candidate {
    RotationFit fit;
    double mismatch = 0;
  };
  std::vector<Candidate> cands;
  const double w_max = 2 * kPi * cfg.max_spin_rps;
  const int n_max = int(std::ceil(w_max * dt / (2 * kPi))) + 1;
  for (int k = -n_max; k <= n_max; ++k) {
    const double w = (theta + 2 * kPi * k) / dt;
    if (std::abs(w) > w_max) continue;
    Candidate c;
    c.fit = fitRotation(o, tau, axis * w, o.front().world_from_ball, cfg.outlier_rad);
    if (c.fit.n_used < cfg.min_orientations) continue;
    if (c.fit.w_radps.norm() > w_max * 1.05) continue;
    cands.push_back(std::move(c));
  }
  if (cands.empty()) return est;
  // Uneven steps separate aliases (a wrong one misses the orientations off the common grid):
  // keep those that explain the most orientations about as well as the best.
  int most = 0;
  for (const auto& c : cands) most = std::max(most, c.fit.n_used);
  double best_rms = std::numeric_limits<double>::infinity();
  for (const auto& c : cands)
    if (c.fit.n_used == most) best_rms = std::min(best_rms, c.fit.rms_rad);
  std::vector<Candidate> fitting;
  for (auto& c : cands)
    if (c.fit.n_used == most && c.fit.rms_rad <= 2.0 * best_rms + 1.0 * kDeg)
      fitting.push_back(std::move(c));
  // Two candidates may converge to the same spin: keep one of each.
  std::vector<Candidate> distinct;
  for (auto& c : fitting) {
    bool dup = false;
    for (const auto& d : distinct)
      dup = dup || (d.fit.w_radps - c.fit.w_radps).norm() < 0.05 * w_max;
    if (!dup) distinct.push_back(std::move(c));
  }
  if (kin && !kin->v_mps.empty()) {
    for (auto& c : distinct) {
      double sq = 0;
      for (std::size_t i = 0; i < kin->v_mps.size(); ++i) {
        physics::BallState s;
        s.v_mps = kin->v_mps[i];
        s.w_radps = c.fit.w_radps;
        sq += (physics::acceleration(flight, s) - kin->a_mps2[i]).squaredNorm();
      }
      c.mismatch = std::sqrt(sq / double(kin->v_mps.size()));
    }
    std::sort(distinct.begin(), distinct.end(),
              [](const auto& a, const auto& b) { return a.mismatch < b.mismatch; });
  } else {
    std::sort(distinct.begin(), distinct.end(),
              [](const auto& a, const auto& b) { return a.fit.rms_rad < b.fit.rms_rad; });
  }
  const Candidate& win = distinct.front();
  est.w_radps = win.fit.w_radps;
  est.used = win.fit.n_used;
  est.rms_rad = win.fit.rms_rad;
  est.candidates = int(distinct.size());
  est.magnus_mismatch_mps2 = win.mismatch;
  if (distinct.size() == 1) {
    est.status = SpinStatus::Ok;
  } else {
    est.runner_up_mismatch_mps2 = distinct[1].mismatch;
    const bool separated = kin && !kin->v_mps.empty() &&
                           distinct[1].mismatch - win.mismatch > cfg.magnus_margin_mps2 &&
                           distinct[1].mismatch >= cfg.magnus_ratio * win.mismatch;
    est.status = separated ? SpinStatus::Ok : SpinStatus::Ambiguous;
  }
  return est;
}

}  // namespace rallies::label
