#include "rallies/eval/tracking_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "bounce_scoring.hpp"

#include "rallies/core/error.hpp"
#include "rallies/core/triangulation.hpp"
#include "rallies/label/trajectory_fit.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/track/init.hpp"
#include "rallies/track/prediction.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::eval {

const char* toString(MeasurementSource s) {
  switch (s) {
    case MeasurementSource::EventPositionVelocity:
      return "event cameras, position + velocity";
    case MeasurementSource::EventPosition:
      return "event cameras, position only";
    case MeasurementSource::FramePosition:
      return "frame cameras (pseudo ground truth)";
    case MeasurementSource::EventPositionVelocitySpin:
      return "event cameras, position + velocity, and spin";
  }
  return "?";
}

namespace {

struct Segment {
  const sim::Rally* rally = nullptr;
  double start_s = 0;
  double bounce_s = 0;
  Vec3 bounce_p{0, 0, 0};
  std::uint64_t id = 0;
};

using Acc = detail::BounceAcc;
using detail::predictAndScore;

// The stand-in event-camera measurements of a generated rally, and the frame cameras' pseudo
// ground truth.
class Measurer {
 public:
  explicit Measurer(const TrackingEvalConfig& c)
      : c_(c),
        events_(detail::eventCameras(c.rig), c.pixel_sigma_px, c.velocity_sigma_px_per_ms,
                c.spin_sigma_radps) {}
  // Event-camera measurements at `rate` over [t0, t1].
  [[nodiscard]] std::vector<track::Measurement> events(const sim::Rally& r, double t0, double t1,
                                                       double rate, bool velocity,
                                                       std::mt19937_64& rng) const {
    return events_.events([&r](double t) { return r.trajectory.stateAt(t); }, t0, t1, rate,
                          velocity, rng);
  }
  // Frame-camera pseudo ground truth on the trigger grid.
  [[nodiscard]] std::vector<track::Measurement> frames(const sim::Rally& r, double t0, double t1,
                                                       std::mt19937_64& rng) const {
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<track::Measurement> out;
    const double dt = 1.0 / c_.frame_rate_hz;
    for (double t = std::ceil(t0 / dt) * dt; t <= t1 + 1e-9; t += dt) {
      track::Measurement m;
      m.t_s = t;
      m.p_m = r.trajectory.stateAt(t).p_m + c_.frame_sigma_m * Vec3(g(rng), g(rng), g(rng));
      m.cov_p_m2 = Mat3::Identity() * c_.frame_sigma_m * c_.frame_sigma_m;
      out.push_back(m);
    }
    return out;
  }

 private:
  const TrackingEvalConfig& c_;
  detail::StandInMeasurer events_;
};

}  // namespace

TrackingEvalResult evaluateTracking(const TrackingEvalConfig& cfg,
                                    const std::function<void(double)>& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (cfg.init_ms.empty() || cfg.horizons_ms.empty()) throw Error("tracking evaluation: no cells");
  const double max_init = *std::max_element(cfg.init_ms.begin(), cfg.init_ms.end()) * 1e-3;
  const double max_h = *std::max_element(cfg.horizons_ms.begin(), cfg.horizons_ms.end()) * 1e-3;
  const double need_s =
      std::max(max_init + max_h, (cfg.rate_study_init_ms + cfg.rate_study_horizon_ms) * 1e-3) +
      0.002;
  // The world's physics differs from the filter's.
  physics::Environment truth = cfg.environment;
  truth.flight.k_drag_per_m *= 1.0 + cfg.mismatch;
  truth.flight.k_magnus *= 1.0 - cfg.mismatch;
  const sim::RallyGenerator gen(cfg.preset, truth, cfg.seed);
  std::vector<sim::Rally> rallies;
  std::vector<Segment> segs;
  rallies.reserve(cfg.segments + 16);
  for (std::size_t i = 0; segs.size() < cfg.segments && i < 20 * cfg.segments + 100; ++i) {
    rallies.push_back(gen.generate(i));
    const sim::Rally& r = rallies.back();
    for (std::size_t k = 0; k < r.contacts.size() && segs.size() < cfg.segments; ++k) {
      const auto& c = r.contacts[k];
      if (c.type != physics::ContactType::Table) continue;
      // From the contact before it, or, for a launched ball's first bounce, from the launch.
      const double start = k > 0 ? r.contacts[k - 1].t_s : r.trajectory.startTime();
      if (c.t_s - start < need_s) continue;
      segs.push_back({nullptr, start, c.t_s, c.before.p_m, (std::uint64_t(i) << 16) + k});
    }
  }
  // Pointers only once the vector stops growing.
  {
    std::size_t s = 0;
    for (std::size_t i = 0; i < rallies.size() && s < segs.size(); ++i) {
      while (s < segs.size() && (segs[s].id >> 16) == i) segs[s++].rally = &rallies[i];
    }
  }
  if (segs.empty()) throw Error("tracking evaluation: no segment with a table bounce long enough");
  const Measurer meas(cfg);
  TrackingEvalResult res;
  res.segments = segs.size();
  res.init_ms = cfg.init_ms;
  res.horizons_ms = cfg.horizons_ms;
  const std::size_t ni = cfg.init_ms.size(), nh = cfg.horizons_ms.size();
  std::vector<std::vector<std::vector<Acc>>> acc(
      kMeasurementSources, std::vector<std::vector<Acc>>(ni, std::vector<Acc>(nh)));
  std::vector<Acc> rate_pv(cfg.rates_hz.size()), rate_p(cfg.rates_hz.size());
  for (std::size_t s = 0; s < segs.size(); ++s) {
    const Segment& g = segs[s];
    for (std::size_t a = 0; a < ni; ++a) {
      for (std::size_t b = 0; b < nh; ++b) {
        const double h = cfg.horizons_ms[b] * 1e-3;
        const double t_pred = g.bounce_s - h;
        const double t0 = t_pred - cfg.init_ms[a] * 1e-3;
        std::mt19937_64 rng(cfg.seed * 1000003 + g.id * 131 + a * 17 + b);
        const auto ev_spin = meas.events(*g.rally, t0, t_pred, cfg.rate_hz, true, rng);
        auto ev = ev_spin;
        for (auto& m : ev) m.w_radps.reset();
        auto ev_pos = ev;
        for (auto& m : ev_pos) m.v_mps.reset();
        const auto fr = meas.frames(*g.rally, t0, t_pred, rng);
        predictAndScore(cfg.ekf, cfg.environment, ev_spin, h, g.bounce_s, g.bounce_p,
                        ev_spin.size(), acc[3][a][b], cfg.init);
        // Everything in the initialisation interval initialises (as in the paper).
        predictAndScore(cfg.ekf, cfg.environment, ev, h, g.bounce_s, g.bounce_p, ev.size(),
                        acc[0][a][b], cfg.init);
        predictAndScore(cfg.ekf, cfg.environment, ev_pos, h, g.bounce_s, g.bounce_p, ev_pos.size(),
                        acc[1][a][b], cfg.init);
        predictAndScore(cfg.ekf, cfg.environment, fr, h, g.bounce_s, g.bounce_p, fr.size(),
                        acc[2][a][b], cfg.init);
      }
    }
    for (std::size_t q = 0; q < cfg.rates_hz.size(); ++q) {
      const double h = cfg.rate_study_horizon_ms * 1e-3;
      const double t_pred = g.bounce_s - h;
      const double t0 = t_pred - cfg.rate_study_init_ms * 1e-3;
      std::mt19937_64 rng(cfg.seed * 7919 + g.id * 31 + q);
      auto ev = meas.events(*g.rally, t0, t_pred, cfg.rates_hz[q], true, rng);
      for (auto& m : ev) m.w_radps.reset();
      auto ev_pos = ev;
      for (auto& m : ev_pos) m.v_mps.reset();
      predictAndScore(cfg.ekf, cfg.environment, ev, h, g.bounce_s, g.bounce_p, ev.size(),
                      rate_pv[q], cfg.init);
      predictAndScore(cfg.ekf, cfg.environment, ev_pos, h, g.bounce_s, g.bounce_p, ev_pos.size(),
                      rate_p[q], cfg.init);
    }
    if (progress) progress(double(s + 1) / double(segs.size()));
  }
  res.table.assign(kMeasurementSources,
                   std::vector<std::vector<BounceErrors>>(ni, std::vector<BounceErrors>(nh)));
  for (int src = 0; src < kMeasurementSources; ++src)
    for (std::size_t a = 0; a < ni; ++a)
      for (std::size_t b = 0; b < nh; ++b)
        res.table[std::size_t(src)][a][b] = acc[std::size_t(src)][a][b].done();
  for (std::size_t q = 0; q < cfg.rates_hz.size(); ++q)
    res.rates.push_back({cfg.rates_hz[q], rate_pv[q].done(), rate_p[q].done()});
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

RealFlightEval evaluateRealFlights(const std::vector<io::MeasuredFlight>& flights,
                                   const physics::Environment& env_in,
                                   const std::vector<double>& horizons_ms, double init_ms,
                                   double sigma_m, const track::EkfConfig& ekf_in,
                                   double z_offset_m, double spin_sigma_radps,
                                   const track::InitConfig& init) {
  // The data's table is not where ours is (its origin is not the table centre): the bounce
  // plane z = 0 is all the prediction needs, so the table is made large and the only obstacle.
  physics::Environment env = env_in;
  env.table.length_m = 100.0;
  env.table.width_m = 100.0;
  track::EkfConfig ekf = ekf_in;
  ekf.propagator.contacts = physics::maskOf(physics::ContactType::Table);
  RealFlightEval out;
  out.horizons_ms = horizons_ms;
  out.flights = flights.size();
  out.position_sigma_m = sigma_m;
  std::vector<Acc> acc(horizons_ms.size());
  for (const auto& raw : flights) {
    // The SpinDOE z axis is the ball centre's height minus its radius (the offset the physics
    // calibration fits, docs/physics.md): shift to ball-centre heights.
    io::MeasuredFlight f = raw;
    for (auto& p : f.p_m) p.z() += z_offset_m;
    const std::size_t n = f.t_s.size();
    if (n < 10) continue;
    // The bounce: the lowest point near the table height with rising neighbours.
    std::size_t ib = 0;
    for (std::size_t i = 1; i + 1 < n; ++i)
      if (f.p_m[i].z() < f.p_m[ib].z()) ib = i;
    if (ib < 5 || ib + 2 >= n || f.p_m[ib].z() > 0.08) continue;
    // Refine with a quadratic through the last points before it: z(t) = R.
    std::vector<double> t, z, x, y;
    for (std::size_t i = ib >= 8 ? ib - 7 : 0; i < ib; ++i) {
      t.push_back(f.t_s[i]);
      x.push_back(f.p_m[i].x());
      y.push_back(f.p_m[i].y());
      z.push_back(f.p_m[i].z());
    }
    if (t.size() < 4) continue;
    const double tr = t.back();
    const auto cx = label::fitPolynomial(t, x, 2, tr);
    const auto cy = label::fitPolynomial(t, y, 2, tr);
    const auto cz = label::fitPolynomial(t, z, 2, tr);
    // Root of cz0 + cz1 u + cz2 u^2 = R after the last point, within one sample interval.
    double u_b = 0;
    {
      const double a2 = cz[2], a1 = cz[1], a0 = cz[0] - kBallRadiusM;
      double best = 1e9;
      const double disc = a1 * a1 - 4 * a2 * a0;
      if (std::abs(a2) > 1e-12 && disc >= 0) {
        for (double r : {(-a1 - std::sqrt(disc)) / (2 * a2), (-a1 + std::sqrt(disc)) / (2 * a2)})
          if (r > -0.002 && r < best) best = r;
      }
      if (best > 0.05) continue;
      u_b = best;
    }
    const double t_b = tr + u_b;
    const Vec3 p_b(cx[0] + cx[1] * u_b + cx[2] * u_b * u_b, cy[0] + cy[1] * u_b + cy[2] * u_b * u_b,
                   kBallRadiusM);
    bool used = false;
    for (std::size_t h = 0; h < horizons_ms.size(); ++h) {
      const double t_pred = t_b - horizons_ms[h] * 1e-3;
      std::vector<track::Measurement> m;
      for (std::size_t i = 0; i < n && f.t_s[i] <= t_pred; ++i) {
        if (!m.empty() && f.t_s[i] <= m.back().t_s) continue;  // times rounded to 1 ms
        track::Measurement mi;
        mi.t_s = f.t_s[i];
        mi.p_m = f.p_m[i];
        mi.cov_p_m2 = Mat3::Identity() * sigma_m * sigma_m;
        if (spin_sigma_radps > 0 && f.has_spin) {
          mi.w_radps = f.spin_radps;
          mi.cov_w_rad2ps2 = Mat3::Identity() * spin_sigma_radps * spin_sigma_radps;
        }
        m.push_back(mi);
      }
      if (m.size() < 3) continue;
      std::size_t n_init = 0;
      while (n_init < m.size() && m[n_init].t_s - m.front().t_s <= init_ms * 1e-3 + 1e-9) ++n_init;
      predictAndScore(ekf, env, m, horizons_ms[h] * 1e-3, t_b, p_b,
                      std::max<std::size_t>(n_init, 3), acc[h], init);
      used = true;
    }
    out.usable += used;
  }
  for (const auto& a : acc) out.errors.push_back(a.done());
  return out;
}

void drawRateStudy(const TrackingEvalResult& r, const std::filesystem::path& png) {
  if (r.rates.empty()) throw Error("no update-rate study to draw");
  viz::Canvas c(1000, 436);
  double emax = 1, tmax = 1;
  for (const auto& p : r.rates) {
    emax = std::max({emax, p.position.error_cm_mean + p.position.error_cm_std,
                     p.position_velocity.error_cm_mean + p.position_velocity.error_cm_std});
    tmax = std::max({tmax, p.position.dt_ms_std, p.position_velocity.dt_ms_std});
  }
  const double x1 = r.rates.back().rate_hz * 1.05;
  // The titles sit 26 px above the frames: room for them.
  const viz::PlotFrame fe(70, 56, 400, 320, 0, x1, 0, emax * 1.1);
  const viz::PlotFrame ft(570, 56, 400, 320, 0, x1, 0, tmax * 1.1);
  fe.drawAxes(c, "measurement rate (Hz)", "bounce error (cm)", "bounce point error, 100 ms ahead");
  ft.drawAxes(c, "measurement rate (Hz)", "Delta T std (ms)", "bounce timing spread");
  const auto series = [&](bool vel, viz::Color col) {
    std::vector<Vec2> e, t;
    for (const auto& p : r.rates) {
      const auto& b = vel ? p.position_velocity : p.position;
      e.push_back(fe.toPx(p.rate_hz, b.error_cm_mean));
      t.push_back(ft.toPx(p.rate_hz, b.dt_ms_std));
    }
    c.polyline(e, col, 2);
    c.polyline(t, col, 2);
    for (const auto& q : e) c.circle(q, 4, col, -1);
    for (const auto& q : t) c.circle(q, 4, col, -1);
  };
  series(true, viz::palette(0));
  series(false, viz::palette(1));
  c.text(Vec2(90, 78), "position + velocity", viz::palette(0));
  c.text(Vec2(90, 98), "position only", viz::palette(1));
  c.savePng(png);
}

}  // namespace rallies::eval
