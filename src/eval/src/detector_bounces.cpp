#include "rallies/eval/detector_bounces.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <random>

#include "bounce_scoring.hpp"
#include "rallies/core/error.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/truth.hpp"

namespace rallies::eval {
namespace fs = std::filesystem;

const char* toString(DetectorBounceSource s) {
  switch (s) {
    case DetectorBounceSource::DetectorPositionVelocity:
      return "detector, position + velocity";
    case DetectorBounceSource::DetectorPosition:
      return "detector, position only";
    case DetectorBounceSource::StandInPositionVelocity:
      return "stand-in (Table V noise), position + velocity";
    case DetectorBounceSource::StandInPosition:
      return "stand-in (Table V noise), position only";
  }
  return "?";
}

DetectorBounceResult evaluateDetectorBounces(detect::Detector& model,
                                             const std::vector<fs::path>& recordings,
                                             const DetectorBounceConfig& cfg,
                                             const std::function<void(double)>& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (cfg.init_ms.empty() || cfg.horizons_ms.empty())
    throw Error("detector bounce study: no initialisation interval or horizon");
  if (recordings.empty()) throw Error("detector bounce study: no recording");
  const double max_init = *std::max_element(cfg.init_ms.begin(), cfg.init_ms.end()) * 1e-3;
  const double max_h = *std::max_element(cfg.horizons_ms.begin(), cfg.horizons_ms.end()) * 1e-3;
  for (int d : cfg.rate_divisors)
    if (d < 1) throw Error("detector bounce study: a rate divisor must be at least 1");
  const double need_s =
      std::max(max_init + max_h, (cfg.rate_study_init_ms + cfg.rate_study_horizon_ms) * 1e-3) +
      0.002;
  const double period_s = double(cfg.measure.period_us) * 1e-6;
  const std::size_t ni = cfg.init_ms.size(), nh = cfg.horizons_ms.size();
  std::vector<std::vector<std::vector<detail::BounceAcc>>> acc(
      kDetectorBounceSources,
      std::vector<std::vector<detail::BounceAcc>>(ni, std::vector<detail::BounceAcc>(nh)));
  std::vector<std::array<detail::BounceAcc, kDetectorBounceSources>> rate_acc(
      cfg.rate_divisors.size());
  DetectorBounceResult res;
  res.recordings = recordings.size();
  res.init_ms = cfg.init_ms;
  res.horizons_ms = cfg.horizons_ms;
  res.min_flight_ms = need_s * 1e3;
  // The recordings fly with measure.environment; the filter's model is off by `mismatch`.
  physics::Environment filter_env = cfg.measure.environment;
  filter_env.flight.k_drag_per_m /= 1.0 + cfg.mismatch;
  filter_env.flight.k_magnus /= 1.0 - cfg.mismatch;
  std::vector<double> pos_err, vel_err;
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    const fs::path& rec = recordings[r];
    const sim::RecordingInfo info = sim::readRecordingInfo(rec, sim::FrameFiles::Optional);
    const sim::TruthBall truth = sim::TruthBall::read(rec);
    const auto contacts = sim::readTruthContacts(rec);
    const DetectorMeasurements dm = detectorMeasurements(model, rec, cfg.measure);
    pos_err.insert(pos_err.end(), dm.position_error_mm.begin(), dm.position_error_mm.end());
    vel_err.insert(vel_err.end(), dm.velocity_error_mps.begin(), dm.velocity_error_mps.end());
    res.measurements += dm.measurements.size();
    res.ticks += dm.ticks;
    res.searches += dm.searches;
    // The stand-in measures in the recording's event cameras, as the detector does (the rig may
    // hold more than the recording simulated).
    std::vector<CameraModel> recorded;
    for (const auto& [name, file] : info.event_files) recorded.push_back(info.rig.camera(name));
    const detail::StandInMeasurer stand_in(recorded, cfg.measure.pixel_sigma_px,
                                           cfg.measure.velocity_sigma_px_per_ms, 0.0);
    const auto state_at = [&truth](double t) { return truth.at(TimeUs(std::llround(t * 1e6))); };
    for (std::size_t k = 1; k < contacts.size(); ++k) {
      const auto& c = contacts[k];
      if (c.type != physics::ContactType::Table) continue;
      const double bounce_s = double(c.t_us) * 1e-6;
      if (bounce_s - double(contacts[k - 1].t_us) * 1e-6 < need_s) continue;
      if (!truth.covers(c.t_us)) continue;
      ++res.segments;
      // One cell: the measurements of [t0, t_pred] on every `every`-th tick, both sources.
      const auto cell = [&](double t0, double t_pred, double h, int every, std::uint64_t seed,
                            const std::array<detail::BounceAcc*, kDetectorBounceSources>& out) {
        const auto on_grid = [&](double t) { return std::llround(t / period_s) % every == 0; };
        std::vector<track::Measurement> det;
        for (const auto& m : dm.measurements)
          if (m.t_s >= t0 - 1e-9 && m.t_s <= t_pred + 1e-9 && on_grid(m.t_s)) det.push_back(m);
        auto det_pos = det;
        for (auto& m : det_pos) m.v_mps.reset();
        // The stand-in on the same tick grid as the detector.
        std::mt19937_64 rng(seed);
        const double step_s = period_s * every;
        const double t0_grid = std::ceil(t0 / step_s - 1e-9) * step_s;
        const auto si = stand_in.events(state_at, t0_grid, t_pred, 1.0 / step_s, true, rng);
        auto si_pos = si;
        for (auto& m : si_pos) m.v_mps.reset();
        const std::vector<track::Measurement>* runs[kDetectorBounceSources] = {&det, &det_pos, &si,
                                                                               &si_pos};
        for (int src = 0; src < kDetectorBounceSources; ++src) {
          // Everything in the initialisation interval initialises (as in the paper).
          detail::predictAndScore(cfg.ekf, filter_env, *runs[src], h, bounce_s, c.p_m,
                                  runs[src]->size(), *out[std::size_t(src)]);
        }
      };
      for (std::size_t a = 0; a < ni; ++a) {
        for (std::size_t b = 0; b < nh; ++b) {
          const double h = cfg.horizons_ms[b] * 1e-3;
          const double t_pred = bounce_s - h;
          cell(t_pred - cfg.init_ms[a] * 1e-3, t_pred, h, 1,
               cfg.seed * 1000003 + r * 7919 + k * 131 + a * 17 + b,
               {&acc[0][a][b], &acc[1][a][b], &acc[2][a][b], &acc[3][a][b]});
        }
      }
      for (std::size_t q = 0; q < cfg.rate_divisors.size(); ++q) {
        // The interval ends at the last tick of this rate before the prediction time, so that
        // it holds init * rate + 1 measurements at every rate (two at 100 Hz over 10 ms).
        const double h = cfg.rate_study_horizon_ms * 1e-3;
        const double step_s = period_s * cfg.rate_divisors[q];
        const double t_pred = std::floor((bounce_s - h) / step_s + 1e-9) * step_s;
        auto& ra = rate_acc[q];
        cell(t_pred - cfg.rate_study_init_ms * 1e-3, t_pred, h, cfg.rate_divisors[q],
             cfg.seed * 7919 + r * 104729 + k * 31 + q, {&ra[0], &ra[1], &ra[2], &ra[3]});
      }
    }
    if (progress) progress(double(r + 1) / double(recordings.size()));
  }
  if (res.segments == 0)
    throw Error("detector bounce study: no table bounce with " +
                std::to_string(int(std::lround(need_s * 1e3))) +
                " ms of flight before it in the recordings (the longest --init-ms plus the longest "
                "--horizons-ms, at least the update-rate study's, plus 2 ms)");
  res.table.assign(kDetectorBounceSources,
                   std::vector<std::vector<BounceErrors>>(ni, std::vector<BounceErrors>(nh)));
  for (int s = 0; s < kDetectorBounceSources; ++s)
    for (std::size_t a = 0; a < ni; ++a)
      for (std::size_t b = 0; b < nh; ++b)
        res.table[std::size_t(s)][a][b] = acc[std::size_t(s)][a][b].done();
  for (std::size_t q = 0; q < cfg.rate_divisors.size(); ++q) {
    DetectorBounceResult::RatePoint rp;
    rp.rate_hz = 1.0 / (period_s * cfg.rate_divisors[q]);
    for (int src = 0; src < kDetectorBounceSources; ++src)
      rp.errors[std::size_t(src)] = rate_acc[q][std::size_t(src)].done();
    res.rates.push_back(rp);
  }
  res.position_error_mm = meanAndStd(pos_err);
  res.median_position_error_mm = medianOf(pos_err);
  res.velocity_error_mps = meanAndStd(vel_err);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

}  // namespace rallies::eval
