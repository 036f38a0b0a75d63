#include "rallies/core/triangulation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rallies {

const char* toString(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::Ok:
      return "ok";
    case TriangulationStatus::TooFewViews:
      return "too_few_views";
    case TriangulationStatus::Degenerate:
      return "degenerate";
  }
  return "?";
}

Vec3 triangulateDlt(std::span<const CameraModel> cameras, std::span<const Observation> obs) {
  Eigen::MatrixXd A(2 * obs.size(), 4);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const CameraModel& cam = cameras[obs[i].camera];
    const Pose cw = cam.world_from_camera.inverse();
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = cw.R;
    P.col(3) = cw.t;
    const Vec2 xn = pixelToNormalised(cam, obs[i].uv_px);  // undistorted
    Eigen::RowVector4d r1 = xn.x() * P.row(2) - P.row(0);
    Eigen::RowVector4d r2 = xn.y() * P.row(2) - P.row(1);
    A.row(Eigen::Index(2 * i)) = r1 / std::max(r1.norm(), 1e-12);
    A.row(Eigen::Index(2 * i + 1)) = r2 / std::max(r2.norm(), 1e-12);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  if (std::abs(X(3)) < 1e-12) return X.head<3>() * 1e12;
  return X.head<3>() / X(3);
}

Triangulation refineTriangulation(std::span<const CameraModel> cameras,
                                  std::span<const Observation> obs, const Vec3& p0,
                                  int max_iterations) {
  Triangulation out;
  out.p_m = p0;
  out.inlier.assign(obs.size(), true);
  out.residual_px.assign(obs.size(), std::numeric_limits<double>::infinity());
  const auto evaluate = [&](const Vec3& p, Mat3* H, Vec3* g, double* cost) {
    if (H) H->setZero();
    if (g) g->setZero();
    *cost = 0;
    for (const auto& o : obs) {
      const auto pr = projectWithJacobian(cameras[o.camera], p);
      if (!pr) return false;
      const double w = 1.0 / (o.sigma_px * o.sigma_px);
      const Vec2 r = pr->uv_px - o.uv_px;
      *cost += w * r.squaredNorm();
      if (H) *H += w * pr->J_px_per_m.transpose() * pr->J_px_per_m;
      if (g) *g += w * pr->J_px_per_m.transpose() * r;
    }
    return true;
  };
  double cost = 0;
  Mat3 H;
  Vec3 g;
  if (!evaluate(out.p_m, &H, &g, &cost)) {
    out.status = TriangulationStatus::Degenerate;
    return out;
  }
  double lambda = 1e-6;
  for (int it = 0; it < max_iterations; ++it) {
    Mat3 Hd = H;
    Hd.diagonal() *= 1.0 + lambda;
    const Vec3 step = Hd.ldlt().solve(-g);
    if (!step.allFinite()) break;
    const Vec3 p_new = out.p_m + step;
    double cost_new = 0;
    if (evaluate(p_new, nullptr, nullptr, &cost_new) && cost_new <= cost) {
      out.p_m = p_new;
      const double gain = cost - cost_new;
      evaluate(out.p_m, &H, &g, &cost);
      lambda = std::max(lambda * 0.3, 1e-9);
      if (step.norm() < 1e-9 || gain < 1e-12 * (1 + cost)) break;
    } else {
      lambda *= 10;
      if (lambda > 1e6) break;
    }
  }
  double sum2 = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto pr = project(cameras[obs[i].camera], out.p_m);
    if (!pr) {
      out.status = TriangulationStatus::Degenerate;
      return out;
    }
    out.residual_px[i] = (*pr - obs[i].uv_px).norm();
    sum2 += out.residual_px[i] * out.residual_px[i];
  }
  out.rms_px = obs.empty() ? 0.0 : std::sqrt(sum2 / double(obs.size()));
  const Eigen::FullPivLU<Mat3> lu(H);
  if (!lu.isInvertible() || lu.rcond() < 1e-12) {
    out.status = TriangulationStatus::Degenerate;
    return out;
  }
  out.cov_m2 = lu.inverse();
  std::vector<std::size_t> cams;
  for (const auto& o : obs) cams.push_back(o.camera);
  std::sort(cams.begin(), cams.end());
  out.views = int(std::unique(cams.begin(), cams.end()) - cams.begin());
  out.status = TriangulationStatus::Ok;
  return out;
}

namespace {

// For a point, the best observation of each camera within the inlier threshold.
struct Consensus {
  std::vector<std::size_t> chosen;  // indices into obs
  double sum_err = 0;
};

Consensus consensusAt(std::span<const CameraModel> cameras, std::span<const Observation> obs,
                      const Vec3& p, double inlier_px) {
  Consensus c;
  std::vector<double> best_err(cameras.size(), inlier_px);
  std::vector<std::size_t> best(cameras.size(), obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto pr = project(cameras[obs[i].camera], p);
    if (!pr) continue;
    const double e = (*pr - obs[i].uv_px).norm();
    if (e < best_err[obs[i].camera]) {
      best_err[obs[i].camera] = e;
      best[obs[i].camera] = i;
    }
  }
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    if (best[k] < obs.size()) {
      c.chosen.push_back(best[k]);
      c.sum_err += best_err[k];
    }
  }
  return c;
}

bool better(const Consensus& a, const Consensus& b) {
  if (a.chosen.size() != b.chosen.size()) return a.chosen.size() > b.chosen.size();
  return a.sum_err < b.sum_err;
}

}  // namespace

Triangulation triangulate(std::span<const CameraModel> cameras, std::span<const Observation> obs,
                          const TriangulationOptions& options) {
  Triangulation out;
  out.residual_px.assign(obs.size(), std::numeric_limits<double>::infinity());
  out.inlier.assign(obs.size(), false);
  std::vector<std::size_t> cams;
  for (const auto& o : obs) cams.push_back(o.camera);
  std::sort(cams.begin(), cams.end());
  const int distinct = int(std::unique(cams.begin(), cams.end()) - cams.begin());
  if (distinct < std::max(2, options.min_views)) return out;

  std::vector<std::size_t> use;
  if (!options.robust) {
    for (std::size_t i = 0; i < obs.size(); ++i) use.push_back(i);
  } else {
    Consensus best;
    std::size_t tried = 0;
    for (std::size_t i = 0; i < obs.size() && tried < options.max_pairs; ++i) {
      for (std::size_t j = i + 1; j < obs.size() && tried < options.max_pairs; ++j) {
        if (obs[i].camera == obs[j].camera) continue;
        ++tried;
        const Observation pair[2] = {obs[i], obs[j]};
        const Vec3 p = triangulateDlt(cameras, pair);
        if (!p.allFinite() || p.norm() > 1e6) continue;
        const Consensus c = consensusAt(cameras, obs, p, options.inlier_px);
        if (better(c, best)) best = c;
      }
    }
    use = best.chosen;
  }
  if (int(use.size()) < std::max(2, options.min_views)) return out;

  std::vector<std::size_t> refined;  // the observations the returned point is refined from
  for (int round = 0; round < 2; ++round) {
    std::vector<Observation> sel;
    for (std::size_t i : use) sel.push_back(obs[i]);
    const Triangulation r =
        refineTriangulation(cameras, sel, triangulateDlt(cameras, sel), options.max_iterations);
    if (!r.ok()) {
      out.status = r.status;
      return out;
    }
    out.p_m = r.p_m;
    out.cov_m2 = r.cov_m2;
    out.rms_px = r.rms_px;
    out.views = r.views;
    refined = use;
    if (!options.robust) break;
    // Re-select with the refined point (a camera may switch to a better candidate).
    const Consensus c = consensusAt(cameras, obs, out.p_m, options.inlier_px);
    std::vector<std::size_t> next = c.chosen;
    std::sort(next.begin(), next.end());
    std::sort(use.begin(), use.end());
    if (next == use || int(next.size()) < std::max(2, options.min_views)) break;
    use = next;
  }
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto pr = project(cameras[obs[i].camera], out.p_m);
    if (pr) out.residual_px[i] = (*pr - obs[i].uv_px).norm();
  }
  for (std::size_t i : refined) out.inlier[i] = true;
  out.status = out.views >= std::max(2, options.min_views) ? TriangulationStatus::Ok
                                                           : TriangulationStatus::TooFewViews;
  return out;
}

std::optional<Vec3> triangulateVelocity(std::span<const CameraModel> cameras, const Vec3& p,
                                        std::span<const ImageVelocity> vel, Mat3* cov) {
  if (vel.size() < 2) return std::nullopt;
  Mat3 H = Mat3::Zero();
  Vec3 g = Vec3::Zero();
  for (const auto& u : vel) {
    const auto pr = projectWithJacobian(cameras[u.camera], p);
    if (!pr) return std::nullopt;
    const double w = 1.0 / (u.sigma_px_per_s * u.sigma_px_per_s);
    H += w * pr->J_px_per_m.transpose() * pr->J_px_per_m;
    g += w * pr->J_px_per_m.transpose() * u.uv_px_per_s;
  }
  const Eigen::FullPivLU<Mat3> lu(H);
  if (!lu.isInvertible() || lu.rcond() < 1e-12) return std::nullopt;
  if (cov) *cov = lu.inverse();
  return Vec3(lu.solve(g));
}

}  // namespace rallies
