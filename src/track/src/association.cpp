#include "rallies/track/association.hpp"

#include <Eigen/Dense>

namespace rallies::track {

Association associate(std::span<const CameraModel> cameras, std::span<const CameraDetection> dets,
                      double t_s, const std::optional<GatePrediction>& pred,
                      const AssociationConfig& c) {
  Association out;
  std::vector<Observation> obs;
  std::vector<std::size_t> which;
  const double s2 = c.pixel_sigma_px * c.pixel_sigma_px;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const auto& d = dets[i];
    if (d.camera >= cameras.size() || d.confidence < c.min_confidence || !d.uv_px.allFinite())
      continue;
    if (pred) {
      const auto pr = projectWithJacobian(cameras[d.camera], pred->p_m);
      if (!pr) {
        ++out.gated_out;
        continue;
      }
      const Mat2 S =
          pr->J_px_per_m * pred->cov_m2 * pr->J_px_per_m.transpose() + Mat2::Identity() * s2;
      const Vec2 y = d.uv_px - pr->uv_px;
      if (y.dot(S.ldlt().solve(y)) > c.gate_chi2) {
        ++out.gated_out;
        continue;
      }
    }
    obs.push_back({d.camera, d.uv_px, c.pixel_sigma_px});
    which.push_back(i);
  }
  TriangulationOptions opt;
  opt.inlier_px = c.inlier_px;
  const Triangulation tr = triangulate(cameras, obs, opt);
  if (!tr.ok()) return out;
  Measurement m;
  m.t_s = t_s;
  m.p_m = tr.p_m;
  m.cov_p_m2 = tr.cov_m2;
  std::vector<ImageVelocity> vel;
  for (std::size_t k = 0; k < obs.size(); ++k) {
    if (!tr.inlier[k]) continue;
    out.used.push_back(which[k]);
    const auto& d = dets[which[k]];
    if (d.velocity_px_per_ms)
      vel.push_back({d.camera, *d.velocity_px_per_ms * 1e3, c.velocity_sigma_px_per_ms * 1e3});
  }
  Mat3 cov_v;
  if (const auto v = triangulateVelocity(cameras, tr.p_m, vel, &cov_v)) {
    if (v->allFinite() && v->norm() <= c.max_speed_mps) {
      m.v_mps = *v;
      m.cov_v_m2ps2 = cov_v;
    } else {
      out.velocity_dropped = true;
    }
  }
  out.measurement = m;
  return out;
}

}  // namespace rallies::track
