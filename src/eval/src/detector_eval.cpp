#include "rallies/eval/detector_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/QR>

#include "rallies/core/error.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/eval/crop_stats.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::eval {
namespace fs = std::filesystem;

MeanStd meanAndStd(const std::vector<double>& v) {
  MeanStd m;
  m.n = v.size();
  if (v.empty()) return m;
  for (double x : v) m.mean += x / double(v.size());
  for (double x : v) m.std += (x - m.mean) * (x - m.mean) / double(v.size());
  m.std = std::sqrt(m.std);
  return m;
}

double medianOf(std::vector<double> v) {
  return quantiles(std::move(v)).median;
}

namespace {

// The recordings' names in the per-camera results: each folder's own name, or, where two of them
// share it (rally_00000 of two data sets), its parent's and its own. A trailing separator is
// ignored. Names that still clash are an Error, so that no camera takes another's entry.
std::vector<std::string> recordingNames(const std::vector<fs::path>& recordings) {
  const auto base = [](const fs::path& p, int levels) {
    fs::path q = p.lexically_normal();
    if (q.filename().empty()) q = q.parent_path();
    return levels == 1 ? q.filename().string()
                       : (q.parent_path().filename() / q.filename()).generic_string();
  };
  for (int levels = 1; levels <= 2; ++levels) {
    std::vector<std::string> names;
    for (const auto& r : recordings) names.push_back(base(r, levels));
    std::vector<std::string> sorted = names;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end()) return names;
  }
  throw Error(
      "detector evaluation: two recordings of the same name in folders of the same name; "
      "give each recording once");
}

/// Angle between the answer's and the truth's image velocities (deg); 180 for a zero answer.
double angleErrorDeg(const detect::Detection& a, const detect::BallTarget& t) {
  const double ts = std::hypot(t.vx_px_per_ms, t.vy_px_per_ms);
  const double ps = std::hypot(a.vx_px_per_ms, a.vy_px_per_ms);
  const double dot = a.vx_px_per_ms * t.vx_px_per_ms + a.vy_px_per_ms * t.vy_px_per_ms;
  const double c = ps > 0 && ts > 0 ? std::clamp(dot / (ps * ts), -1.0, 1.0) : -1.0;
  return std::acos(c) * 180.0 / std::numbers::pi;
}

struct Collector {
  DetectorMetrics m;
  std::vector<double> err, iou, speed, angle, radius;

  /// Scores one window; fills `w`'s answer and detected flag.
  void add(const detect::CameraData::Label& truth, const std::vector<detect::Detection>& dets,
           const DetectorEvalConfig& cfg, DetectorWindow& w) {
    ++m.windows;
    const detect::Detection* best = nullptr;
    for (const auto& d : dets)
      if (d.confidence >= cfg.threshold && (!best || d.confidence > best->confidence)) best = &d;
    if (best) w.answer = *best;
    if (!truth.visible) {
      ++m.absent;
      if (best) ++m.false_positives;
      return;
    }
    ++m.visible;
    if (!best) return;
    const auto& b = truth.ball;
    const double e = std::hypot(best->x_px - b.x_px, best->y_px - b.y_px);
    if (e > std::max(cfg.match_min_px, cfg.match_radius_factor * b.r_px)) return;
    ++m.detected;
    w.detected = true;
    err.push_back(e);
    iou.push_back(detect::circleIoU(best->x_px, best->y_px, best->r_px, b.x_px, b.y_px, b.r_px));
    radius.push_back(std::abs(best->r_px - b.r_px));
    const double ts = std::hypot(b.vx_px_per_ms, b.vy_px_per_ms);
    const double ps = std::hypot(best->vx_px_per_ms, best->vy_px_per_ms);
    speed.push_back(std::abs(ps - ts));
    if (ts >= cfg.min_speed_for_angle_px_per_ms) angle.push_back(angleErrorDeg(*best, b));
  }
  void merge(const Collector& o) {
    m.windows += o.m.windows;
    m.visible += o.m.visible;
    m.detected += o.m.detected;
    m.absent += o.m.absent;
    m.false_positives += o.m.false_positives;
    m.ball_free += o.m.ball_free;
    m.ball_free_false_positives += o.m.ball_free_false_positives;
    for (auto [dst, src] : {std::pair{&err, &o.err},
                            {&iou, &o.iou},
                            {&speed, &o.speed},
                            {&angle, &o.angle},
                            {&radius, &o.radius}})
      dst->insert(dst->end(), src->begin(), src->end());
  }
  DetectorMetrics finish() const {
    DetectorMetrics r = m;
    r.error_px = meanAndStd(err);
    r.median_error_px = medianOf(err);
    r.iou = meanAndStd(iou);
    r.speed_error_px_per_ms = meanAndStd(speed);
    r.angle_error_deg = meanAndStd(angle);
    r.radius_error_px = meanAndStd(radius);
    return r;
  }
};

}  // namespace

BallPathEvents ballPathEvents(std::span<const Event> window, const detect::BallTarget& ball,
                              double window_ms, double margin_px) {
  BallPathEvents out;
  if (!(ball.r_px > 0) || !std::isfinite(ball.x_px) || !std::isfinite(ball.y_px)) return out;
  const double reach = ball.r_px + margin_px;
  // The segment from where the centre was at the window's start to where it is at its end.
  const double ax = ball.x_px - ball.vx_px_per_ms * window_ms;
  const double ay = ball.y_px - ball.vy_px_per_ms * window_ms;
  const double dx = ball.x_px - ax, dy = ball.y_px - ay;
  const double len2 = dx * dx + dy * dy;
  double sx = 0, sy = 0;
  for (const Event& e : window) {
    // Pixel centres, the truth's convention (detect::PixelConvention::Projected).
    const double px = double(e.x) + 0.5, py = double(e.y) + 0.5;
    const double ex = px - ax, ey = py - ay;
    const double s = len2 > 0 ? std::clamp((ex * dx + ey * dy) / len2, 0.0, 1.0) : 0.0;
    const double qx = ex - s * dx, qy = ey - s * dy;
    if (qx * qx + qy * qy > reach * reach) continue;
    ++out.events;
    sx += px - ball.x_px;
    sy += py - ball.y_px;
  }
  if (out.events == 0 || len2 <= 0) return out;
  const double len = std::sqrt(len2), ux = dx / len, uy = dy / len;
  const double cx = sx / double(out.events), cy = sy / double(out.events);
  out.centroid_along_px = cx * ux + cy * uy;
  out.centroid_across_px = -cx * uy + cy * ux;  // right of the motion with y down
  return out;
}

DetectorEvalResult evaluateDetector(detect::Detector& model,
                                    const std::vector<fs::path>& recordings,
                                    const DetectorEvalConfig& cfg,
                                    const std::function<void(double)>& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  const detect::ModelConfig& mc = model.config();
  const int m = mc.heads.multiple();
  if (!cfg.full_frame && (cfg.crop_px <= 0 || cfg.crop_px % m != 0))
    throw Error("detector evaluation: the crop size must be a positive multiple of " +
                std::to_string(m) + " px, got " + std::to_string(cfg.crop_px));
  if (cfg.period_us <= 0 || cfg.period_us % 1000 != 0)
    throw Error(
        "detector evaluation: the window period must be a positive multiple of 1000 us "
        "(the truth's 1 kHz grid), got " +
        std::to_string(cfg.period_us));
  if (recordings.empty()) throw Error("detector evaluation: no recording");
  const auto names = recordingNames(recordings);
  DetectorEvalResult res;
  Collector total;
  double infer_s = 0;
  std::size_t infer_windows = 0;
  std::mt19937_64 rng(cfg.seed);
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    auto cams = detect::loadRecordingCameras(recordings[r], detect::LabelSource::Truth);
    for (std::size_t c = 0; c < cams.size(); ++c) {
      const detect::CameraData& cam = cams[c];
      Collector col;
      int W = cfg.crop_px, H = cfg.crop_px;
      if (cfg.full_frame) {
        W = (cam.width_px + m - 1) / m * m;
        H = (cam.height_px + m - 1) / m * m;
      }
      detect::InputSpec spec = mc.input;
      spec.width_px = W;
      spec.height_px = H;
      std::vector<const detect::CameraData::Label*> labels;
      const TimeUs t_first = cam.events.empty() ? 0 : cam.events.front().t_us + spec.window_us;
      for (const auto& l : cam.labels)
        if (!cam.events.empty() && l.t_us >= t_first && l.t_us <= cam.events.back().t_us &&
            l.t_us % cfg.period_us == 0)
          labels.push_back(&l);
      if (cfg.max_windows_per_camera > 0 && labels.size() > cfg.max_windows_per_camera) {
        // An even subsample, deterministic.
        std::vector<const detect::CameraData::Label*> sub;
        for (std::size_t i = 0; i < cfg.max_windows_per_camera; ++i)
          sub.push_back(labels[i * labels.size() / cfg.max_windows_per_camera]);
        labels = std::move(sub);
      }
      std::uniform_real_distribution<double> jit(-cfg.crop_jitter_px, cfg.crop_jitter_px);
      for (std::size_t i0 = 0; i0 < labels.size(); i0 += std::size_t(cfg.batch)) {
        const std::size_t n = std::min<std::size_t>(std::size_t(cfg.batch), labels.size() - i0);
        std::vector<std::vector<float>> data(n, std::vector<float>(spec.size()));
        std::vector<detect::Detector::Input> inputs(n);
        for (std::size_t k = 0; k < n; ++k) {
          const auto& l = *labels[i0 + k];
          int x0 = 0, y0 = 0;
          if (!cfg.full_frame) {
            double cx = std::clamp(l.ball.x_px, 0.0, double(cam.width_px - 1));
            double cy = std::clamp(l.ball.y_px, 0.0, double(cam.height_px - 1));
            if (!std::isfinite(cx) || !std::isfinite(cy)) {
              cx = cam.width_px / 2.0;
              cy = cam.height_px / 2.0;
            }
            if (l.visible) {
              cx += jit(rng);
              cy += jit(rng);
            }
            x0 = detect::cropOrigin(cx, W, cam.width_px);
            y0 = detect::cropOrigin(cy, H, cam.height_px);
          }
          detect::renderCrop(cam.window(l.t_us, spec.window_us), l.t_us, spec, x0, y0, {}, data[k]);
          inputs[k] = {data[k], x0, y0, l.t_us};
        }
        const auto t0 = std::chrono::steady_clock::now();
        const auto dets = model.detect(inputs, H, W, cfg.threshold, cfg.nms_iou);
        infer_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        infer_windows += n;
        for (std::size_t k = 0; k < n; ++k) {
          const auto& l = *labels[i0 + k];
          DetectorWindow w;
          w.camera = names[r] + "/" + cam.camera;
          w.t_us = l.t_us;
          w.visible = l.visible;
          w.truth = l.ball;
          w.crop_x0_px = inputs[k].x0_px;
          w.crop_y0_px = inputs[k].y0_px;
          const auto events = cam.window(l.t_us, spec.window_us);
          w.events = events.size();
          if (l.visible) w.ball = ballPathEvents(events, l.ball, 1e-3 * double(spec.window_us));
          col.add(l, dets[k], cfg, w);
          res.windows.push_back(std::move(w));
        }
        if (!cfg.full_frame && cfg.ball_free_crops) {
          // One crop per window away from the ball, all of the batch in one call.
          std::vector<detect::Detector::Input> free;
          for (std::size_t k = 0; k < n; ++k) {
            const auto& l = *labels[i0 + k];
            const auto w = cam.window(l.t_us, spec.window_us);
            double cx = cam.width_px / 2.0, cy = cam.height_px / 2.0;
            for (int attempt = 0; attempt < 30 && !w.empty(); ++attempt) {
              const Event& e = w[std::uniform_int_distribution<std::size_t>(0, w.size() - 1)(rng)];
              if (!l.visible || std::abs(e.x - l.ball.x_px) > W ||
                  std::abs(e.y - l.ball.y_px) > H) {
                cx = e.x;
                cy = e.y;
                break;
              }
            }
            const int x0 = detect::cropOrigin(cx, W, cam.width_px);
            const int y0 = detect::cropOrigin(cy, H, cam.height_px);
            // Skip a crop that still holds the ball.
            if (l.visible && l.ball.x_px + l.ball.r_px >= x0 &&
                l.ball.x_px - l.ball.r_px < x0 + W && l.ball.y_px + l.ball.r_px >= y0 &&
                l.ball.y_px - l.ball.r_px < y0 + H)
              continue;
            detect::renderCrop(w, l.t_us, spec, x0, y0, {}, data[k]);
            free.push_back({data[k], x0, y0, l.t_us});
          }
          const auto free_dets = model.detect(free, H, W, cfg.threshold, cfg.nms_iou);
          col.m.ball_free += free.size();
          for (const auto& d : free_dets) col.m.ball_free_false_positives += d.empty() ? 0 : 1;
        }
        if (progress)
          progress((double(r) +
                    (double(c) + double(i0 + n) / double(labels.size())) / double(cams.size())) /
                   double(recordings.size()));
      }
      res.per_recording.emplace_back(names[r] + "/" + cam.camera, col.finish());
      total.merge(col);
    }
  }
  res.all = total.finish();
  res.inference_ms_per_window = infer_windows ? 1e3 * infer_s / double(infer_windows) : 0.0;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

double CameraDraw::lagMs() const {
  return cutoff_hz > 0 ? 1e3 / (2.0 * std::numbers::pi * cutoff_hz) : 0.0;
}

std::vector<CameraDraw> cameraDraws(const std::string& lab, const DetectorEvalResult& result,
                                    const std::vector<fs::path>& recordings) {
  std::map<std::string, sim::EventSensorConfig> sensors;
  const auto names = recordingNames(recordings);
  for (std::size_t ri = 0; ri < recordings.size(); ++ri) {
    const auto& rec = recordings[ri];
    const auto info = sim::readRecordingInfo(rec, sim::FrameFiles::Optional);
    for (std::size_t k = 0; k < info.event_files.size(); ++k) {
      const auto& name = info.event_files[k].first;
      if (k >= info.event_sensors.size() || !info.event_sensors[k])
        throw Error("'" + rec.string() + "': camera " + name +
                    " has no sensor entry in recording.yaml (not made by rallies simulate), so "
                    "its draws are unknown");
      sensors[names[ri] + "/" + name] = *info.event_sensors[k];
    }
  }
  std::vector<CameraDraw> out;
  for (const auto& [camera, m] : result.per_recording) {
    const auto it = sensors.find(camera);
    if (it == sensors.end())
      throw Error("camera " + camera + " is in the evaluation but not in the recordings given");
    const auto& s = it->second;
    out.push_back({lab, camera, m, 0.5 * (s.contrast_on + s.contrast_off), s.cutoff_hz,
                   double(s.refractory_us), s.shot_noise_rate_hz});
  }
  return out;
}

DrawFit fitErrorOnDraws(const std::vector<CameraDraw>& cameras) {
  std::vector<const CameraDraw*> used;
  std::vector<std::string> labs;
  for (const auto& c : cameras) {
    if (c.metrics.detected == 0) continue;
    used.push_back(&c);
    if (std::find(labs.begin(), labs.end(), c.lab) == labs.end()) labs.push_back(c.lab);
  }
  if (labs.empty())
    throw Error("fitting the error on the sensor draws: no camera has a detected window");
  DrawFit fit;
  fit.reference_lab = labs.front();
  fit.terms.push_back({"intercept"});
  for (std::size_t l = 1; l < labs.size(); ++l) fit.terms.push_back({"lab " + labs[l]});
  fit.terms.push_back({"contrast"});
  fit.terms.push_back({"lag (ms)"});
  const auto p = Eigen::Index(fit.terms.size());
  const auto n = Eigen::Index(used.size());
  if (n < p + 2)
    throw Error("fitting the error on the sensor draws: " + std::to_string(n) +
                " cameras with detections for " + std::to_string(p) + " terms (needs at least " +
                std::to_string(p + 2) + ")");
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, p);
  Eigen::VectorXd y(n), w(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const CameraDraw& c = *used[std::size_t(i)];
    X(i, 0) = 1.0;
    const auto lab = std::find(labs.begin(), labs.end(), c.lab) - labs.begin();
    if (lab > 0) X(i, lab) = 1.0;
    X(i, p - 2) = c.contrast;
    X(i, p - 1) = c.lagMs();
    y(i) = c.metrics.error_px.mean;
    w(i) = double(c.metrics.detected);
  }
  const Eigen::VectorXd sw = w.array().sqrt();
  const Eigen::MatrixXd Xw = sw.asDiagonal() * X;
  const Eigen::VectorXd yw = sw.asDiagonal() * y;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Xw);
  if (qr.rank() < p)
    throw Error(
        "fitting the error on the sensor draws: the cameras' labs and draws do not vary enough to "
        "separate " +
        std::to_string(p) + " terms");
  const Eigen::VectorXd beta = qr.solve(yw);
  const Eigen::VectorXd resid = yw - Xw * beta;
  const double sigma2 = resid.squaredNorm() / double(n - p);
  const Eigen::MatrixXd cov = sigma2 * (Xw.transpose() * Xw).inverse();
  for (Eigen::Index k = 0; k < p; ++k) {
    fit.terms[std::size_t(k)].coefficient = beta(k);
    fit.terms[std::size_t(k)].std_error = std::sqrt(std::max(0.0, cov(k, k)));
  }
  const double ybar = (w.array() * y.array()).sum() / w.sum();
  const double ss_tot = (w.array() * (y.array() - ybar).square()).sum();
  fit.r2 = ss_tot > 0 ? 1.0 - resid.squaredNorm() / ss_tot : 0.0;
  fit.cameras = std::size_t(n);
  return fit;
}

namespace {

/// Throws Error unless `edges` start at 0 and increase (`what`: "speed", "event"; `unit`).
template <typename T>
void checkBinEdges(const char* fn, const char* what, const char* unit,
                   const std::vector<T>& edges) {
  if (edges.empty() || edges.front() != T(0))
    throw Error(std::string(fn) + ": the " + what + " bins' edges must start at 0 " + unit);
  for (std::size_t i = 1; i < edges.size(); ++i)
    if (!(edges[i] > edges[i - 1]))
      throw Error(std::string(fn) + ": the " + what + " bins' edges must increase");
}

/// The bin of `value` among edges that start at 0 (the last bin is open above).
template <typename T>
std::size_t binOf(const std::vector<T>& edges, T value) {
  return std::size_t(std::upper_bound(edges.begin(), edges.end(), value) - edges.begin()) - 1;
}

double trueImageSpeed(const DetectorWindow& w) {
  return std::hypot(w.truth.vx_px_per_ms, w.truth.vy_px_per_ms);
}

double centreErrorPx(const DetectorWindow& w) {
  return std::hypot(w.answer.x_px - w.truth.x_px, w.answer.y_px - w.truth.y_px);
}

/// The answer's offset from the truth along the true motion (positive ahead); `speed` > 0.
double alongMotionPx(const DetectorWindow& w, double speed) {
  return ((w.answer.x_px - w.truth.x_px) * w.truth.vx_px_per_ms +
          (w.answer.y_px - w.truth.y_px) * w.truth.vy_px_per_ms) /
         speed;
}

/// The answer's offset from the truth across the true motion (positive to its right in the image,
/// y down); `speed` > 0.
double acrossMotionPx(const DetectorWindow& w, double speed) {
  return (-(w.answer.x_px - w.truth.x_px) * w.truth.vy_px_per_ms +
          (w.answer.y_px - w.truth.y_px) * w.truth.vx_px_per_ms) /
         speed;
}

}  // namespace

std::vector<SpeedBin> bySpeed(const std::vector<DetectorWindow>& windows,
                              const std::vector<double>& edges,
                              double min_speed_for_angle_px_per_ms) {
  checkBinEdges("bySpeed", "speed", "px/ms", edges);
  std::vector<SpeedBin> bins(edges.size());
  std::vector<std::vector<double>> err(edges.size()), ang(edges.size()), along(edges.size());
  for (std::size_t i = 0; i < edges.size(); ++i) {
    bins[i].min_px_per_ms = edges[i];
    bins[i].max_px_per_ms =
        i + 1 < edges.size() ? edges[i + 1] : std::numeric_limits<double>::infinity();
  }
  for (const auto& w : windows) {
    if (!w.visible) continue;
    const double ts = trueImageSpeed(w);
    const std::size_t i = binOf(edges, ts);
    ++bins[i].visible;
    if (!w.detected) continue;
    ++bins[i].detected;
    err[i].push_back(centreErrorPx(w));
    if (ts >= min_speed_for_angle_px_per_ms) {
      ang[i].push_back(angleErrorDeg(w.answer, w.truth));
      along[i].push_back(alongMotionPx(w, ts));
    }
  }
  for (std::size_t i = 0; i < bins.size(); ++i) {
    bins[i].error_px = meanAndStd(err[i]);
    bins[i].angle_error_deg = meanAndStd(ang[i]);
    bins[i].median_along_px = medianOf(along[i]);
  }
  return bins;
}

std::vector<BallEventsBin> byBallEvents(const std::vector<DetectorWindow>& windows,
                                        const std::vector<double>& speed_edges,
                                        const std::vector<std::size_t>& event_edges,
                                        double min_speed_for_along_px_per_ms) {
  checkBinEdges("byBallEvents", "speed", "px/ms", speed_edges);
  checkBinEdges("byBallEvents", "event", "events", event_edges);
  const std::size_t ns = speed_edges.size(), ne = event_edges.size();
  std::vector<BallEventsBin> cells(ns * ne);
  std::vector<std::vector<double>> err(cells.size()), along(cells.size()), cen(cells.size());
  for (std::size_t i = 0; i < ns; ++i)
    for (std::size_t k = 0; k < ne; ++k) {
      BallEventsBin& b = cells[i * ne + k];
      b.min_px_per_ms = speed_edges[i];
      b.max_px_per_ms = i + 1 < ns ? speed_edges[i + 1] : std::numeric_limits<double>::infinity();
      b.min_events = event_edges[k];
      b.max_events = k + 1 < ne ? event_edges[k + 1] : std::numeric_limits<std::size_t>::max();
    }
  for (const auto& w : windows) {
    if (!w.visible) continue;
    const double ts = trueImageSpeed(w);
    const std::size_t c = binOf(speed_edges, ts) * ne + binOf(event_edges, w.ball.events);
    ++cells[c].visible;
    const bool moving = ts >= min_speed_for_along_px_per_ms;
    if (moving && w.ball.events > 0) cen[c].push_back(w.ball.centroid_along_px);
    if (!w.detected) continue;
    ++cells[c].detected;
    err[c].push_back(centreErrorPx(w));
    if (moving) along[c].push_back(alongMotionPx(w, ts));
  }
  std::vector<BallEventsBin> out;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (cells[c].visible == 0) continue;
    cells[c].error_px = meanAndStd(err[c]);
    cells[c].median_along_px = along[c].empty() ? 0.0 : medianOf(along[c]);
    cells[c].median_centroid_along_px = cen[c].empty() ? 0.0 : medianOf(cen[c]);
    cells[c].along_n = along[c].size();
    cells[c].centroid_n = cen[c].size();
    out.push_back(cells[c]);
  }
  return out;
}

std::vector<DirectionBin> byDirection(const std::vector<DetectorWindow>& windows,
                                      const std::vector<double>& speed_edges, int sectors,
                                      double min_speed_px_per_ms) {
  checkBinEdges("byDirection", "speed", "px/ms", speed_edges);
  if (sectors < 1 || sectors > 360)
    throw Error("byDirection: the number of direction sectors must lie in 1 .. 360, not " +
                std::to_string(sectors));
  if (!(min_speed_px_per_ms > 0))
    throw Error("byDirection: the least speed with a direction must be positive (px/ms)");
  const std::size_t ns = speed_edges.size(), nd = std::size_t(sectors);
  const double width_deg = 360.0 / double(sectors);
  std::vector<DirectionBin> cells(ns * nd);
  std::vector<std::vector<double>> err(cells.size()), along(cells.size()), across(cells.size()),
      cen(cells.size());
  for (std::size_t i = 0; i < ns; ++i)
    for (std::size_t k = 0; k < nd; ++k) {
      DirectionBin& b = cells[i * nd + k];
      b.min_px_per_ms = speed_edges[i];
      b.max_px_per_ms = i + 1 < ns ? speed_edges[i + 1] : std::numeric_limits<double>::infinity();
      b.sector = int(k);
      b.centre_deg = double(k) * width_deg;
    }
  for (const auto& w : windows) {
    if (!w.visible) continue;
    const double ts = trueImageSpeed(w);
    if (!(ts >= min_speed_px_per_ms)) continue;
    double deg = std::atan2(w.truth.vy_px_per_ms, w.truth.vx_px_per_ms) * 180.0 / std::numbers::pi;
    // Sector k covers [k - 1/2, k + 1/2) widths around its centre.
    deg = std::fmod(deg + 0.5 * width_deg + 720.0, 360.0);
    const std::size_t k = std::min(nd - 1, std::size_t(deg / width_deg));
    const std::size_t c = binOf(speed_edges, ts) * nd + k;
    ++cells[c].visible;
    if (w.ball.events > 0) cen[c].push_back(w.ball.centroid_along_px);
    if (!w.detected) continue;
    ++cells[c].detected;
    err[c].push_back(centreErrorPx(w));
    along[c].push_back(alongMotionPx(w, ts));
    across[c].push_back(acrossMotionPx(w, ts));
  }
  std::vector<DirectionBin> out;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (cells[c].visible == 0) continue;
    cells[c].error_px = meanAndStd(err[c]);
    cells[c].along_px = meanAndStd(along[c]);
    cells[c].across_px = meanAndStd(across[c]);
    cells[c].median_centroid_along_px = cen[c].empty() ? 0.0 : medianOf(cen[c]);
    cells[c].centroid_n = cen[c].size();
    out.push_back(cells[c]);
  }
  return out;
}

std::string directionName(const DirectionBin& bin, int sectors) {
  static const char* const kNames[8] = {"right", "down-right", "down", "down-left",
                                        "left",  "up-left",    "up",   "up-right"};
  if (sectors == 8 && bin.sector >= 0 && bin.sector < 8) return kNames[bin.sector];
  char text[32];
  std::snprintf(text, sizeof text, "%g deg", bin.centre_deg);
  return text;
}

std::map<std::string, std::vector<DetectorWindow>> byCameraName(
    const std::vector<DetectorWindow>& windows) {
  std::map<std::string, std::vector<DetectorWindow>> groups;
  for (const auto& w : windows) {
    const auto slash = w.camera.rfind('/');
    groups[slash == std::string::npos ? w.camera : w.camera.substr(slash + 1)].push_back(w);
  }
  return groups;
}

std::map<std::string, std::vector<SpeedBin>> bySpeedPerCamera(
    const std::vector<DetectorWindow>& windows, const std::vector<double>& edges,
    double min_speed_for_angle_px_per_ms) {
  std::map<std::string, std::vector<SpeedBin>> out;
  for (const auto& [name, ws] : byCameraName(windows))
    out[name] = bySpeed(ws, edges, min_speed_for_angle_px_per_ms);
  return out;
}

LabelBias labelBias(const std::vector<Vec2>& estimates, const std::vector<Vec2>& labels) {
  if (estimates.size() != labels.size()) {
    throw Error("labelBias: " + std::to_string(estimates.size()) + " estimates for " +
                std::to_string(labels.size()) + " labels");
  }
  std::vector<double> x, y, along, across;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const Vec2 d = estimates[i] - labels[i];
    x.push_back(d.x());
    y.push_back(d.y());
    const Vec2 step = labels[i] - Vec2(31.0, 31.0);
    if (step.norm() < 3.0) continue;
    const Vec2 u = step.normalized();
    along.push_back(d.dot(u));
    across.push_back(u.x() * d.y() - u.y() * d.x());
  }
  LabelBias b;
  b.median_offset_px = Vec2(medianOf(x), medianOf(y));
  b.median_along_px = medianOf(along);
  b.median_across_px = medianOf(across);
  return b;
}

RealCropsResult evaluateRealCrops(detect::Detector& model, const std::vector<io::EventCrop>& crops,
                                  double threshold) {
  const detect::ModelConfig& mc = model.config();
  constexpr int S = io::kCropSizePx;
  RealCropsResult res;
  res.crops = crops.size();
  std::vector<double> err, cerr, radii;
  res.per_crop.resize(crops.size());
  const std::size_t per = std::size_t(mc.in_channels) * S * S;
  const std::size_t batch = 32;
  for (std::size_t i0 = 0; i0 < crops.size(); i0 += batch) {
    const std::size_t n = std::min(batch, crops.size() - i0);
    std::vector<std::vector<float>> data(n, std::vector<float>(per, 0.0F));
    std::vector<detect::Detector::Input> inputs(n);
    for (std::size_t k = 0; k < n; ++k) {
      const io::EventCrop& c = crops[i0 + k];
      for (int y = 0; y < S; ++y)
        for (int x = 0; x < S; ++x)
          if (c.at(x, y))
            for (int ch = 0; ch < mc.in_channels; ++ch)
              data[k][std::size_t((ch * S + y) * S + x)] = 1.0F;
      if (const auto m = c.centroid()) {
        res.per_crop[i0 + k].centroid_x_px = m->x();
        res.per_crop[i0 + k].centroid_y_px = m->y();
        cerr.push_back((*m - c.centre_px).norm());
      }
      inputs[k] = {data[k], 0, 0, 0};
    }
    const auto dets = model.detect(inputs, S, S, threshold);
    for (std::size_t k = 0; k < n; ++k) {
      if (dets[k].empty()) continue;  // sorted by confidence after suppression
      const auto& d = dets[k].front();
      res.per_crop[i0 + k].answer = d;
      ++res.detected;
      err.push_back(
          std::hypot(d.x_px - crops[i0 + k].centre_px.x(), d.y_px - crops[i0 + k].centre_px.y()));
      radii.push_back(d.r_px);
    }
  }
  res.median_error_px = medianOf(err);
  res.mean_error_px = meanAndStd(err).mean;
  res.centroid_median_error_px = medianOf(cerr);
  res.centroid_mean_error_px = meanAndStd(cerr).mean;
  res.median_radius_px = medianOf(radii);
  std::vector<Vec2> answers, answer_labels, centroids, centroid_labels;
  for (std::size_t i = 0; i < crops.size(); ++i) {
    const auto& p = res.per_crop[i];
    if (p.answer.confidence > 0.0) {
      answers.emplace_back(p.answer.x_px, p.answer.y_px);
      answer_labels.push_back(crops[i].centre_px);
    }
    if (crops[i].count() > 0) {
      centroids.emplace_back(p.centroid_x_px, p.centroid_y_px);
      centroid_labels.push_back(crops[i].centre_px);
    }
  }
  res.bias = labelBias(answers, answer_labels);
  res.centroid_bias = labelBias(centroids, centroid_labels);
  return res;
}

std::vector<std::pair<std::size_t, std::size_t>> realCropRecordings(
    const std::vector<io::EventCrop>& crops) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  std::size_t begin = 0;
  for (std::size_t i = 1; i <= crops.size(); ++i)
    if (i == crops.size() || crops[i].centre_px == Vec2(31.0, 31.0)) {
      out.emplace_back(begin, i);
      begin = i;
    }
  if (crops.empty()) out.clear();
  return out;
}

double labelTrackResidual(const std::vector<io::EventCrop>& crops, std::size_t begin,
                          std::size_t end) {
  if (begin > end || end > crops.size())
    throw Error("labelTrackResidual: range [" + std::to_string(begin) + ", " + std::to_string(end) +
                ") outside " + std::to_string(crops.size()) + " crops");
  constexpr int H = 4;
  if (end - begin < 2 * H + 1) return 0.0;
  std::vector<Vec2> track{Vec2::Zero()};
  for (std::size_t i = begin + 1; i < end; ++i)
    track.push_back(track.back() + crops[i].centre_px - Vec2(31.0, 31.0));
  Eigen::Matrix<double, 2 * H, 4> A;
  for (int k = -H, row = 0; k <= H; ++k) {
    if (k == 0) continue;
    for (int c = 0; c < 4; ++c) A(row, c) = std::pow(double(k), c);
    ++row;
  }
  const auto qr = A.colPivHouseholderQr();
  std::vector<double> residuals;
  for (std::size_t j = H; j + H < track.size(); ++j) {
    Eigen::Matrix<double, 2 * H, 2> b;
    for (int k = -H, row = 0; k <= H; ++k) {
      if (k == 0) continue;
      b.row(row++) = track[std::size_t(std::ptrdiff_t(j) + k)].transpose();
    }
    const Eigen::Matrix<double, 4, 2> coef = qr.solve(b);
    residuals.push_back((track[j] - coef.row(0).transpose()).norm());
  }
  return medianOf(residuals);
}

std::vector<RealCropRecording> realCropsByRecording(const std::vector<io::EventCrop>& crops,
                                                    const RealCropsResult& result) {
  if (result.per_crop.size() != crops.size())
    throw Error("realCropsByRecording: " + std::to_string(result.per_crop.size()) +
                " answers for " + std::to_string(crops.size()) + " crops");
  std::vector<RealCropRecording> out;
  for (const auto& [begin, end] : realCropRecordings(crops)) {
    RealCropRecording rec;
    rec.first = begin;
    rec.crops = end - begin;
    std::vector<double> sx, sy, err, cerr;
    std::vector<Vec2> answers, answer_labels, centroids, centroid_labels;
    for (std::size_t i = begin; i < end; ++i) {
      const Vec2 label = crops[i].centre_px;
      if (i > begin) {
        sx.push_back(label.x() - 31.0);
        sy.push_back(label.y() - 31.0);
      }
      const auto& p = result.per_crop[i];
      if (p.answer.confidence > 0.0) {
        ++rec.detected;
        answers.emplace_back(p.answer.x_px, p.answer.y_px);
        answer_labels.push_back(label);
        err.push_back((answers.back() - label).norm());
      }
      if (crops[i].count() > 0) {
        ++rec.with_events;
        centroids.emplace_back(p.centroid_x_px, p.centroid_y_px);
        centroid_labels.push_back(label);
        cerr.push_back((centroids.back() - label).norm());
      }
    }
    rec.median_step_px = Vec2(medianOf(sx), medianOf(sy));
    rec.median_error_px = medianOf(err);
    rec.centroid_median_error_px = medianOf(cerr);
    rec.bias = labelBias(answers, answer_labels);
    rec.centroid_bias = labelBias(centroids, centroid_labels);
    rec.label_track_residual_px = labelTrackResidual(crops, begin, end);
    out.push_back(rec);
  }
  return out;
}

RealCropSpread realCropsWithinRecordings(const std::vector<io::EventCrop>& crops,
                                         const RealCropsResult& result) {
  if (result.per_crop.size() != crops.size())
    throw Error("realCropsWithinRecordings: " + std::to_string(result.per_crop.size()) +
                " answers for " + std::to_string(crops.size()) + " crops");
  RealCropSpread out;
  std::vector<double> answer_label, centroid_label, answer_centroid;
  double lag_num = 0.0, lag_den = 0.0;
  // The distances of `offsets` from their per-axis median, appended to `into`.
  const auto spread = [](const std::vector<Vec2>& offsets, std::vector<double>& into) {
    std::vector<double> x, y;
    for (const Vec2& o : offsets) {
      x.push_back(o.x());
      y.push_back(o.y());
    }
    const Vec2 m(medianOf(x), medianOf(y));
    for (const Vec2& o : offsets) into.push_back((o - m).norm());
  };
  for (const auto& [begin, end] : realCropRecordings(crops)) {
    std::vector<Vec2> al, cl, ac;
    for (std::size_t i = begin; i < end; ++i) {
      const auto& p = result.per_crop[i];
      if (p.answer.confidence <= 0.0 || crops[i].count() == 0) continue;
      const Vec2 answer(p.answer.x_px, p.answer.y_px), centroid(p.centroid_x_px, p.centroid_y_px);
      al.push_back(answer - crops[i].centre_px);
      cl.push_back(centroid - crops[i].centre_px);
      ac.push_back(answer - centroid);
    }
    out.crops += al.size();
    spread(al, answer_label);
    spread(cl, centroid_label);
    spread(ac, answer_centroid);
    if (al.size() < 2) continue;
    Vec2 mean = Vec2::Zero();
    for (const Vec2& o : al) mean += o;
    mean /= double(al.size());
    for (std::size_t k = 0; k < al.size(); ++k) {
      lag_den += (al[k] - mean).squaredNorm();
      if (k > 0) lag_num += (al[k] - mean).dot(al[k - 1] - mean);
    }
  }
  out.answer_label_px = medianOf(answer_label);
  out.centroid_label_px = medianOf(centroid_label);
  out.answer_centroid_px = medianOf(answer_centroid);
  out.answer_label_lag1 = lag_den > 0.0 ? lag_num / lag_den : 0.0;
  return out;
}

std::string imageDirection(const Vec2& motion_px) {
  if (motion_px.norm() == 0.0) return "none";
  static const char* const kNames[8] = {"right", "down-right", "down", "down-left",
                                        "left",  "up-left",    "up",   "up-right"};
  const double a = std::atan2(motion_px.y(), motion_px.x());  // y down: positive is downwards
  const int k = int(std::lround(a / (std::numbers::pi / 4.0)));
  return kNames[(k + 8) % 8];
}

std::vector<RealCropDirection> realCropsByDirection(const std::vector<RealCropRecording>& recs) {
  std::vector<RealCropDirection> out;
  for (const char* name :
       {"right", "down-right", "down", "down-left", "left", "up-left", "up", "up-right", "none"}) {
    RealCropDirection g;
    g.direction = name;
    std::vector<double> err, ox, oy, along, across, cx, cy, calong, cacross;
    for (const RealCropRecording& r : recs) {
      if (imageDirection(r.median_step_px) != name) continue;
      ++g.recordings;
      g.crops += r.crops;
      if (r.with_events > 0) {
        ++g.recordings_with_events;
        cx.push_back(r.centroid_bias.median_offset_px.x());
        cy.push_back(r.centroid_bias.median_offset_px.y());
        calong.push_back(r.centroid_bias.median_along_px);
        cacross.push_back(r.centroid_bias.median_across_px);
      }
      // A recording without an answer has no error to pool (its 0 would pull the median down).
      if (r.detected == 0) continue;
      ++g.answered_recordings;
      err.push_back(r.median_error_px);
      ox.push_back(r.bias.median_offset_px.x());
      oy.push_back(r.bias.median_offset_px.y());
      along.push_back(r.bias.median_along_px);
      across.push_back(r.bias.median_across_px);
    }
    if (g.recordings == 0) continue;
    g.median_error_px = medianOf(err);
    g.bias = {Vec2(medianOf(ox), medianOf(oy)), medianOf(along), medianOf(across)};
    g.centroid_bias = {Vec2(medianOf(cx), medianOf(cy)), medianOf(calong), medianOf(cacross)};
    out.push_back(g);
  }
  return out;
}

}  // namespace rallies::eval
