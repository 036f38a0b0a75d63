#include "rallies/eval/detector_tracking.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/core/triangulation.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/truth.hpp"

namespace rallies::eval {
namespace fs = std::filesystem;

const char* toString(CropPlacement p) {
  return p == CropPlacement::Truth ? "truth" : "tracker";
}

CropPlacement parseCropPlacement(const std::string& s) {
  if (s == "truth") return CropPlacement::Truth;
  if (s == "tracker") return CropPlacement::Tracker;
  throw Error("crop placement must be truth or tracker, got '" + s + "'");
}

DetectorMeasurements detectorMeasurements(detect::Detector& model, const fs::path& recording,
                                          const DetectorTrackingConfig& cfg) {
  if (cfg.period_us <= 0) throw Error("detector tracking: the period must be positive");
  const sim::RecordingInfo info = sim::readRecordingInfo(recording, sim::FrameFiles::Optional);
  const auto cams = detect::loadRecordingCameras(recording, detect::LabelSource::Truth);
  std::vector<CameraModel> models;
  for (const auto& c : cams) models.push_back(info.rig.camera(c.camera));
  const sim::TruthBall truth = sim::TruthBall::read(recording);
  const detect::ModelConfig& mc = model.config();
  const int W = cfg.detector.crop_px;
  const int m = mc.heads.multiple();
  if (W <= 0 || W % m != 0)
    throw Error("detector tracking: the crop size must be a positive multiple of " +
                std::to_string(m) + " px, got " + std::to_string(W));
  detect::InputSpec spec = mc.input;
  spec.width_px = spec.height_px = W;
  // Full-frame searches (Tracker placement): the sensor padded to the network's multiple.
  int full_w = 0, full_h = 0;
  for (const auto& c : cams) {
    full_w = std::max(full_w, (c.width_px + m - 1) / m * m);
    full_h = std::max(full_h, (c.height_px + m - 1) / m * m);
  }
  detect::InputSpec full_spec = mc.input;
  full_spec.width_px = full_w;
  full_spec.height_px = full_h;
  TimeUs t_begin = 0, t_end = 0;
  for (const auto& c : cams) {
    if (c.events.empty() || c.labels.empty()) continue;
    t_begin = std::max(t_begin, c.events.front().t_us + spec.window_us);
    t_end = t_end == 0 ? c.labels.back().t_us : std::min(t_end, c.labels.back().t_us);
  }
  t_begin = (t_begin / cfg.period_us + 1) * cfg.period_us;
  std::mt19937_64 rng(cfg.detector.seed);
  std::uniform_real_distribution<double> jit(-cfg.detector.crop_jitter_px,
                                             cfg.detector.crop_jitter_px);
  const bool closed_loop = cfg.placement == CropPlacement::Tracker;
  track::BallTracker tracker(cfg.environment, cfg.tracker);
  std::optional<track::Measurement> last;  // the latest measurement (Tracker placement)
  TimeUs last_search = std::numeric_limits<TimeUs>::min() / 2;
  DetectorMeasurements out;
  std::vector<std::vector<float>> data(cams.size());
  for (TimeUs t = t_begin; t <= t_end; t += cfg.period_us) {
    ++out.ticks;
    std::vector<detect::Detector::Input> inputs;
    std::vector<std::size_t> which;
    bool search = false;
    if (!closed_loop) {
      for (std::size_t c = 0; c < cams.size(); ++c) {
        const auto& L = cams[c].labels;
        // The camera's truth label nearest to t places the crop (visible labels only).
        const auto it = std::lower_bound(L.begin(), L.end(), t,
                                         [](const auto& l, TimeUs x) { return l.t_us < x; });
        if (it == L.end() || !it->visible) continue;
        data[c].resize(spec.size());
        const int x0 = detect::cropOrigin(it->ball.x_px + jit(rng), W, cams[c].width_px);
        const int y0 = detect::cropOrigin(it->ball.y_px + jit(rng), W, cams[c].height_px);
        detect::renderCrop(cams[c].window(t, spec.window_us), t, spec, x0, y0, {}, data[c]);
        inputs.push_back({data[c], x0, y0, t});
        which.push_back(c);
      }
    } else {
      const double t_s = double(t) * 1e-6;
      std::optional<Vec3> predicted;
      if (last && t - TimeUs(std::llround(last->t_s * 1e6)) <= cfg.lost_after_us) {
        if (const auto e = tracker.estimate()) {
          predicted = tracker.filter().propagator().propagate(e->state, e->t_s, t_s).state.p_m;
        } else {
          predicted = last->p_m + last->v_mps.value_or(Vec3::Zero()) * (t_s - last->t_s);
        }
      }
      if (predicted) {
        for (std::size_t c = 0; c < cams.size(); ++c) {
          const auto uv = project(models[c], *predicted);
          if (!uv || !inImage(models[c], *uv)) continue;
          data[c].resize(spec.size());
          const int x0 = detect::cropOrigin(uv->x(), W, cams[c].width_px);
          const int y0 = detect::cropOrigin(uv->y(), W, cams[c].height_px);
          detect::renderCrop(cams[c].window(t, spec.window_us), t, spec, x0, y0, {}, data[c]);
          inputs.push_back({data[c], x0, y0, t});
          which.push_back(c);
        }
      } else if (t - last_search >= cfg.acquire_period_us) {
        search = true;
        last_search = t;
        ++out.searches;
        for (std::size_t c = 0; c < cams.size(); ++c) {
          data[c].resize(full_spec.size());
          detect::renderCrop(cams[c].window(t, full_spec.window_us), t, full_spec, 0, 0, {},
                             data[c]);
          inputs.push_back({data[c], 0, 0, t});
          which.push_back(c);
        }
      } else {
        ++out.lost_ticks;
      }
    }
    if (inputs.size() < 2) continue;
    const auto dets =
        search ? model.detect(inputs, full_h, full_w, cfg.detector.threshold, cfg.detector.nms_iou)
               : model.detect(inputs, W, W, cfg.detector.threshold, cfg.detector.nms_iou);
    std::vector<Observation> obs;
    std::vector<ImageVelocity> vel;
    for (std::size_t k = 0; k < dets.size(); ++k) {
      if (dets[k].empty()) continue;
      const auto& d = dets[k].front();
      obs.push_back({which[k], Vec2(d.x_px, d.y_px), cfg.pixel_sigma_px});
      vel.push_back({which[k], Vec2(d.vx_px_per_ms, d.vy_px_per_ms) * 1e3,
                     cfg.velocity_sigma_px_per_ms * 1e3});
    }
    if (obs.size() < 2) continue;
    const Triangulation tri = triangulate(models, obs);
    if (!tri.ok()) continue;
    const physics::BallState s = truth.at(t);
    out.position_error_mm.push_back(1e3 * (tri.p_m - s.p_m).norm());
    track::Measurement meas;
    meas.t_s = double(t) * 1e-6;
    meas.p_m = tri.p_m;
    meas.cov_p_m2 = tri.cov_m2;
    std::vector<ImageVelocity> used;
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (tri.inlier[i]) used.push_back(vel[i]);
    Mat3 cov_v;
    if (const auto v = triangulateVelocity(models, tri.p_m, used, &cov_v)) {
      out.velocity_error_mps.push_back((*v - s.v_mps).norm());
      meas.v_mps = *v;
      meas.cov_v_m2ps2 = cov_v;
    }
    if (closed_loop) {
      // A measurement the tracker gates out does not move the crops; a new segment does.
      const track::Accepted acc = tracker.accept(meas);
      if (acc != track::Accepted::Gated) last = meas;
    }
    out.measurements.push_back(meas);
  }
  return out;
}

DetectorTrackingResult evaluateDetectorTracking(detect::Detector& model, const fs::path& recording,
                                                const DetectorTrackingConfig& cfg) {
  const DetectorMeasurements dm = detectorMeasurements(model, recording, cfg);
  const sim::TruthBall truth = sim::TruthBall::read(recording);
  DetectorTrackingResult res;
  res.ticks = dm.ticks;
  res.measured = dm.measurements.size();
  res.with_velocity = dm.velocity_error_mps.size();
  res.searches = dm.searches;
  res.lost_ticks = dm.lost_ticks;
  track::BallTracker tracker(cfg.environment, cfg.tracker);
  std::vector<double> tp, tv;
  for (const auto& m : dm.measurements) {
    tracker.accept(m);
    if (const auto e = tracker.estimate()) {
      const physics::BallState s = truth.at(TimeUs(std::llround(m.t_s * 1e6)));
      tp.push_back(1e3 * (e->state.p_m - s.p_m).norm());
      tv.push_back((e->state.v_mps - s.v_mps).norm());
    }
  }
  res.position_error_mm = meanAndStd(dm.position_error_mm);
  res.median_position_error_mm = medianOf(dm.position_error_mm);
  res.velocity_error_mps = meanAndStd(dm.velocity_error_mps);
  res.tracked_position_error_mm = meanAndStd(tp);
  res.tracked_velocity_error_mps = meanAndStd(tv);
  res.segments = tracker.segments();
  return res;
}

}  // namespace rallies::eval
