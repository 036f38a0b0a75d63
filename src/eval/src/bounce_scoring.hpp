#pragma once
// Internal to the eval module: what the bounce-prediction studies (tracking_eval.cpp,
// detector_bounces.cpp) share: error accumulation, one filter run scored against the true bounce,
// and the stand-in event-camera measurements (exact projections plus Gaussian noise).
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "rallies/core/camera.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/core/triangulation.hpp"
#include "rallies/eval/tracking_eval.hpp"
#include "rallies/physics/ball.hpp"
#include "rallies/track/init.hpp"
#include "rallies/track/prediction.hpp"

namespace rallies::eval::detail {

// The rig's event cameras, in rig order.
inline std::vector<CameraModel> eventCameras(const Rig& rig) {
  std::vector<CameraModel> cams;
  for (std::size_t i : rig.indicesOf(CameraKind::Event)) cams.push_back(rig.cameras[i]);
  return cams;
}

// Accumulates prediction errors.
struct BounceAcc {
  std::vector<double> e_cm, dt_ms;
  int failed = 0;
  [[nodiscard]] BounceErrors done() const {
    BounceErrors b;
    b.n = int(e_cm.size());
    b.failed = failed;
    if (e_cm.empty()) return b;
    const auto meanStd = [](const std::vector<double>& v, double& m, double& s) {
      m = 0;
      for (double x : v) m += x;
      m /= double(v.size());
      s = 0;
      for (double x : v) s += (x - m) * (x - m);
      s = std::sqrt(s / double(v.size()));
    };
    meanStd(e_cm, b.error_cm_mean, b.error_cm_std);
    meanStd(dt_ms, b.dt_ms_mean, b.dt_ms_std);
    double s2 = 0;
    for (double x : e_cm) s2 += x * x;
    b.rmse_cm = std::sqrt(s2 / double(e_cm.size()));
    return b;
  }
};

// Initialises the filter by LM on the first `n_init` measurements, runs it over the rest, predicts
// the bounce and adds its error to `acc` (a failure when any step fails).
inline void predictAndScore(const track::EkfConfig& ekf_cfg, const physics::Environment& env,
                            const std::vector<track::Measurement>& m, double horizon_s,
                            double bounce_s, const Vec3& bounce_p, std::size_t n_init,
                            BounceAcc& acc, const track::InitConfig& init_cfg = {}) {
  if (m.size() < 2) {
    ++acc.failed;
    return;
  }
  track::BallEkf ekf(env, ekf_cfg);
  const std::size_t k = std::min(std::max<std::size_t>(n_init, 2), m.size());
  const std::vector<track::Measurement> first(m.begin(), m.begin() + std::ptrdiff_t(k));
  track::InitResult init;
  try {
    init = track::initialiseFilter(ekf, first, init_cfg);
  } catch (const Error&) {
    ++acc.failed;
    return;
  }
  if (!init.ok) {
    ++acc.failed;
    return;
  }
  for (std::size_t i = k; i < m.size(); ++i) {
    (void)ekf.updatePosition(m[i].t_s, m[i].p_m, m[i].cov_p_m2);
    if (m[i].v_mps) (void)ekf.updateVelocity(m[i].t_s, *m[i].v_mps, m[i].cov_v_m2ps2);
  }
  const auto b = track::predictBounce(ekf.propagator(), ekf.estimate(), horizon_s + 0.15, ekf_cfg);
  if (!b.found) {
    ++acc.failed;
    return;
  }
  acc.e_cm.push_back((b.p_m - bounce_p).norm() * 100.0);
  acc.dt_ms.push_back((b.t_s - bounce_s) * 1000.0);
}

// Stand-in event-camera measurements: the true ball projected into each event camera, Gaussian
// noise on the pixel position and image velocity, triangulated across the cameras that see it.
class StandInMeasurer {
 public:
  using StateAt = std::function<physics::BallState(double t_s)>;
  StandInMeasurer(std::vector<CameraModel> cams, double pixel_sigma_px,
                  double velocity_sigma_px_per_ms, double spin_sigma_radps)
      : cams_(std::move(cams)),
        pixel_sigma_px_(pixel_sigma_px),
        velocity_sigma_px_per_ms_(velocity_sigma_px_per_ms),
        spin_sigma_radps_(spin_sigma_radps) {
    if (cams_.size() < 2) throw Error("tracking evaluation: the rig needs two event cameras");
  }
  // Measurements at `rate` over [t0, t1]; velocities when `velocity`, spins when the spin sigma
  // is positive.
  [[nodiscard]] std::vector<track::Measurement> events(const StateAt& state_at, double t0,
                                                       double t1, double rate, bool velocity,
                                                       std::mt19937_64& rng) const {
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<track::Measurement> out;
    const double dt = 1.0 / rate;
    for (double t = t0; t <= t1 + 1e-9; t += dt) {
      const auto s = state_at(t);
      std::vector<Observation> obs;
      std::vector<ImageVelocity> vel;
      for (std::size_t k = 0; k < cams_.size(); ++k) {
        const auto pr = projectWithJacobian(cams_[k], s.p_m);
        if (!pr || !inImage(cams_[k], pr->uv_px)) continue;
        obs.push_back({k, pr->uv_px + pixel_sigma_px_ * Vec2(g(rng), g(rng)), pixel_sigma_px_});
        const Vec2 u =
            pr->J_px_per_m * s.v_mps + 1e3 * velocity_sigma_px_per_ms_ * Vec2(g(rng), g(rng));
        vel.push_back({k, u, 1e3 * velocity_sigma_px_per_ms_});
      }
      if (obs.size() < 2) continue;
      TriangulationOptions opt;
      opt.robust = false;
      const auto tr = triangulate(cams_, obs, opt);
      if (!tr.ok()) continue;
      track::Measurement m;
      m.t_s = t;
      m.p_m = tr.p_m;
      m.cov_p_m2 = tr.cov_m2;
      if (velocity) {
        Mat3 cov;
        if (const auto v = triangulateVelocity(cams_, tr.p_m, vel, &cov)) {
          m.v_mps = *v;
          m.cov_v_m2ps2 = cov;
        }
      }
      if (spin_sigma_radps_ > 0) {
        m.w_radps = s.w_radps + spin_sigma_radps_ * Vec3(g(rng), g(rng), g(rng));
        m.cov_w_rad2ps2 = Mat3::Identity() * spin_sigma_radps_ * spin_sigma_radps_;
      }
      out.push_back(m);
    }
    return out;
  }

 private:
  std::vector<CameraModel> cams_;
  double pixel_sigma_px_, velocity_sigma_px_per_ms_, spin_sigma_radps_;
};

}  // namespace rallies::eval::detail
