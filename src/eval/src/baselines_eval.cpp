#include "rallies/eval/baselines_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/detect/baseline_protocol.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/io/hdf5_tables.hpp"

namespace rallies::eval {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Trajectory {
  std::size_t camera = 0;
  std::size_t first = 0, last = 0;  ///< label indices, inclusive
};

std::vector<TimeUs> racketContacts(const fs::path& rec) {
  std::vector<TimeUs> out;
  const io::Table t = io::readTable(rec / "truth.h5", "contacts");
  const std::size_t ct = t.column("t_us"), ck = t.column("type");
  for (std::size_t i = 0; i < t.rows(); ++i)
    if (std::lround(t.at(i, ck)) == 3) out.push_back(TimeUs(std::llround(t.at(i, ct))));
  return out;
}

std::vector<Trajectory> findTrajectories(const std::vector<detect::CameraData>& cams,
                                         const std::vector<TimeUs>& hits, TimeUs min_us,
                                         TimeUs init_us) {
  std::vector<Trajectory> out;
  for (std::size_t c = 0; c < cams.size(); ++c) {
    const auto& L = cams[c].labels;
    if (cams[c].events.empty()) continue;
    const TimeUs t_ok = cams[c].events.front().t_us + init_us;
    std::size_t i = 0;
    while (i < L.size()) {
      if (!L[i].visible || L[i].t_us < t_ok) {
        ++i;
        continue;
      }
      std::size_t j = i;
      while (j + 1 < L.size() && L[j + 1].visible &&
             std::none_of(hits.begin(), hits.end(),
                          [&](TimeUs h) { return h > L[j].t_us && h <= L[j + 1].t_us; }))
        ++j;
      if (L[j].t_us - L[i].t_us >= min_us) out.push_back({c, i, j});
      i = j + 1;
    }
  }
  return out;
}

struct Acc {
  MethodResult r;
  std::vector<std::vector<detect::TruthSample>> truth;  ///< baselines: per trajectory
  std::vector<detect::TrajectoryResult> results;
  std::vector<double> err, iou;
  double busy_s = 0;
  std::size_t outputs = 0;
  void finish() {
    r.error_px = meanAndStd(err);
    r.iou = meanAndStd(iou);
    r.update_rate_hz = busy_s > 0 ? double(outputs) / busy_s : 0.0;
  }
};

}  // namespace

BaselineEvalResult evaluateBaselines(const std::vector<fs::path>& recordings,
                                     const BaselineEvalConfig& cfg, detect::Detector* cnn,
                                     const std::function<void(double)>& progress) {
  const auto t_start = Clock::now();
  if (recordings.empty()) throw Error("baseline evaluation: no recording");
  for (const auto& m : cfg.methods) (void)detect::makeBaseline(m, {64, 64}, cfg.configs);
  BaselineEvalResult res;
  std::vector<Acc> acc(cfg.methods.size() + (cnn ? 1 : 0));
  for (std::size_t k = 0; k < cfg.methods.size(); ++k) acc[k].r.method = cfg.methods[k];
  if (cnn) acc.back().r.method = "cnn";
  std::mt19937_64 rng(cfg.cnn.seed);
  for (std::size_t ri = 0; ri < recordings.size(); ++ri) {
    const auto cams = detect::loadRecordingCameras(recordings[ri], detect::LabelSource::Truth);
    const auto trajs = findTrajectories(cams, racketContacts(recordings[ri]), cfg.min_trajectory_us,
                                        cfg.init_window_us);
    res.trajectories += trajs.size();
    for (std::size_t ti = 0; ti < trajs.size(); ++ti) {
      const Trajectory& tr = trajs[ti];
      const detect::CameraData& cam = cams[tr.camera];
      std::vector<detect::TruthSample> truth;
      for (std::size_t i = tr.first; i <= tr.last; ++i) {
        const auto& l = cam.labels[i];
        truth.push_back({l.t_us, l.ball.x_px, l.ball.y_px, l.ball.r_px, l.visible});
      }
      res.labels += truth.size();
      const TimeUs t0 = truth.front().t_us - cfg.init_window_us, t1 = truth.back().t_us;
      const auto lo = std::upper_bound(cam.events.begin(), cam.events.end(), t0,
                                       [](TimeUs t, const Event& e) { return t < e.t_us; });
      const auto hi = std::upper_bound(lo, cam.events.end(), t1,
                                       [](TimeUs t, const Event& e) { return t < e.t_us; });
      const std::span<const Event> events(lo, hi);
      const SensorGeometry sensor{cam.width_px, cam.height_px};
      for (std::size_t k = 0; k < cfg.methods.size(); ++k) {
        auto tracker = detect::makeBaseline(cfg.methods[k], sensor, cfg.configs);
        detect::ProtocolConfig pc;
        pc.init_window_us = cfg.init_window_us;
        pc.hint_from_truth = tracker->roiFromOutside();
        const auto s0 = Clock::now();
        const detect::TrajectoryResult out = detect::runTrajectory(*tracker, events, truth, pc);
        acc[k].busy_s += since(s0);
        acc[k].truth.push_back(truth);
        acc[k].results.push_back(out);
        acc[k].outputs += truth.size();  // label times processed
      }
      if (cnn) {
        Acc& a = acc.back();
        ++a.r.trajectories;
        const detect::ModelConfig& mc = cnn->config();
        detect::InputSpec spec = mc.input;
        spec.width_px = spec.height_px = cfg.cnn.crop_px;
        std::uniform_real_distribution<double> jit(-cfg.cnn.crop_jitter_px, cfg.cnn.crop_jitter_px);
        std::vector<float> input(spec.size());
        bool any = false;
        for (std::size_t i = 0; i < truth.size(); ++i) {
          const auto& l = truth[i];
          const int W = spec.width_px;
          const int x0 = detect::cropOrigin(l.x_px + jit(rng), W, cam.width_px);
          const int y0 = detect::cropOrigin(l.y_px + jit(rng), W, cam.height_px);
          const auto s0 = Clock::now();
          detect::renderCrop(cam.window(l.t_us, spec.window_us), l.t_us, spec, x0, y0, {}, input);
          const detect::Detector::Input in{input, x0, y0, l.t_us};
          const auto dets =
              cnn->detect(std::span(&in, 1), W, W, cfg.cnn.threshold, cfg.cnn.nms_iou);
          a.busy_s += since(s0);
          ++a.outputs;
          ++a.r.labels;
          if (dets[0].empty()) continue;
          const auto& d = dets[0].front();
          const double e = std::hypot(d.x_px - l.x_px, d.y_px - l.y_px);
          if (e > std::max(cfg.cnn.match_min_px, cfg.cnn.match_radius_factor * l.r_px)) continue;
          any = true;
          ++a.r.answered;
          a.err.push_back(e);
          a.iou.push_back(detect::circleIoU(d.x_px, d.y_px, d.r_px, l.x_px, l.y_px, l.r_px));
        }
        if (any) ++a.r.initialised;
      }
      if (progress)
        progress((double(ri) + double(ti + 1) / double(trajs.size())) / double(recordings.size()));
    }
  }
  for (std::size_t k = 0; k < acc.size(); ++k) {
    const bool is_cnn = cnn && k + 1 == acc.size();
    acc[k].finish();
    MethodResult r = acc[k].r;
    if (is_cnn) {
      r.detection_rate = r.labels ? double(r.answered) / double(r.labels) : 0.0;
    } else {
      const detect::ProtocolScores s = detect::scoreBaselines(acc[k].truth, acc[k].results);
      r.trajectories = s.trajectories;
      r.initialised = s.initialised;
      r.detection_rate = s.detection_rate;
      r.answered = s.scored;
      r.labels = s.scored + s.missed;
      r.error_px = {s.error_mean_px, s.error_std_px, s.scored};
      r.iou = {s.iou_mean, s.iou_std, s.scored};
      double sum = 0;
      std::size_t n = 0;
      for (std::size_t t = 0; t < acc[k].truth.size(); ++t) {
        const auto& truth = acc[k].truth[t];
        const auto& out = acc[k].results[t];
        for (std::size_t i = 0; i < truth.size(); ++i) {
          if (!truth[i].visible) continue;
          ++n;
          const bool answered = out.initialised && i < out.outputs.size() && out.outputs[i];
          sum += answered
                     ? std::min(cfg.error_cap_px, std::hypot(out.outputs[i]->x_px - truth[i].x_px,
                                                             out.outputs[i]->y_px - truth[i].y_px))
                     : cfg.error_cap_px;
        }
      }
      r.capped_error_px = n ? sum / double(n) : cfg.error_cap_px;
    }
    res.methods.push_back(r);
  }
  res.wall_s = since(t_start);
  return res;
}

std::vector<std::string> cropBaselineNames() {
  return {"median", "particle", "eros-hough"};
}

std::vector<RealCropsBaseline> baselinesOnRealCrops(const std::vector<io::EventCrop>& crops,
                                                    const detect::BaselineConfigs& configs,
                                                    std::uint64_t seed,
                                                    const std::vector<std::string>& methods) {
  constexpr int S = io::kCropSizePx;
  const auto all = cropBaselineNames();
  for (const auto& m : methods)
    if (std::find(all.begin(), all.end(), m) == all.end())
      throw Error("'" + m +
                  "' does not run on single crops (those that do: median, particle, "
                  "eros-hough)");
  std::vector<RealCropsBaseline> out;
  for (const std::string& name : all) {
    if (!methods.empty() && std::find(methods.begin(), methods.end(), name) == methods.end())
      continue;
    RealCropsBaseline r;
    r.method = name;
    r.crops = crops.size();
    r.answers_px.resize(crops.size());
    std::vector<double> err;
    std::vector<Vec2> answers, labels;
    // The answers in the form of a model's (confidence 1 where answered), for the per-recording
    // split.
    RealCropsResult as_model;
    as_model.crops = crops.size();
    as_model.per_crop.resize(crops.size());
    std::mt19937_64 rng(seed);
    for (const io::EventCrop& c : crops) {
      auto& pc = as_model.per_crop[std::size_t(&c - crops.data())];
      if (const auto m = c.centroid()) {
        pc.centroid_x_px = m->x();
        pc.centroid_y_px = m->y();
      }
      std::vector<Event> ev;
      for (int y = 0; y < S; ++y)
        for (int x = 0; x < S; ++x)
          if (c.at(x, y)) ev.push_back({0, std::uint16_t(x), std::uint16_t(y), 1});
      std::shuffle(ev.begin(), ev.end(), rng);
      for (std::size_t i = 0; i < ev.size(); ++i)
        ev[i].t_us = 1 + TimeUs(i * 1000 / std::max<std::size_t>(1, ev.size()));
      auto tracker = detect::makeBaseline(name, {S, S}, configs);
      if (!tracker->initialise(ev, 1000, nullptr)) continue;
      const auto d = tracker->generate(1000);
      if (!d) continue;
      ++r.answered;
      err.push_back(std::hypot(d->x_px - c.centre_px.x(), d->y_px - c.centre_px.y()));
      answers.emplace_back(d->x_px, d->y_px);
      labels.push_back(c.centre_px);
      pc.answer = *d;
      pc.answer.confidence = 1.0;
      r.answers_px[std::size_t(&c - crops.data())] = Vec2(d->x_px, d->y_px);
    }
    r.median_error_px = medianOf(err);
    r.mean_error_px = meanAndStd(err).mean;
    r.bias = labelBias(answers, labels);
    r.by_direction = realCropsByDirection(realCropsByRecording(crops, as_model));
    out.push_back(r);
  }
  return out;
}

std::vector<AnswerAgreement> answerAgreement(const std::vector<CropAnswers>& sets,
                                             std::size_t* common) {
  const std::size_t n = sets.empty() ? 0 : sets.front().centre_px.size();
  for (const auto& s : sets)
    if (s.centre_px.size() != n)
      throw Error("answer agreement: " + s.name + " has " + std::to_string(s.centre_px.size()) +
                  " crops, " + sets.front().name + " " + std::to_string(n));
  std::vector<std::size_t> all;
  for (std::size_t i = 0; i < n; ++i) {
    bool every = true;
    for (const auto& s : sets) every = every && s.centre_px[i].has_value();
    if (every) all.push_back(i);
  }
  if (common) *common = all.size();
  std::vector<AnswerAgreement> out;
  for (std::size_t a = 0; a < sets.size(); ++a) {
    for (std::size_t b = a + 1; b < sets.size(); ++b) {
      std::vector<double> d;
      d.reserve(all.size());
      for (const std::size_t i : all)
        d.push_back((*sets[a].centre_px[i] - *sets[b].centre_px[i]).norm());
      out.push_back({sets[a].name, sets[b].name, medianOf(d)});
    }
  }
  return out;
}

}  // namespace rallies::eval

namespace rallies::eval {

std::vector<TuningParameter> defaultTuningGrid() {
  return {
      {"eros-hough", "hough.min_z", {3, 5, 8}},
      {"eros-hough", "hough.min_support", {0.2, 0.3, 0.4}},
      {"eros-hough", "hough.active_threshold", {50, 76, 120}},
      {"median", "roi_half_size_px", {20, 30, 45}},
      {"median", "window_us", {500, 1000, 2000}},
      {"median", "min_events", {6, 12, 24}},
      {"particle", "sigma_px", {1, 2, 3}},
      {"particle", "truethresh", {0.3, 0.4, 0.5}},
      {"particle", "negbias", {2, 3, 6}},
      {"alberico", "threshold", {0.05, 0.1, 0.2}},
      {"alberico", "dbscan_eps", {0.03, 0.05, 0.08}},
      {"alberico", "min_circularity", {0.5, 0.6, 0.7}},
  };
}

TuningResult tuneBaselines(const std::vector<fs::path>& recordings, const BaselineEvalConfig& start,
                           const TuningConfig& tc, const std::function<void(double)>& progress) {
  const auto t0 = Clock::now();
  if (tc.grid.empty()) throw Error("baseline tuning: no parameter to tune");
  if (tc.passes < 1) throw Error("baseline tuning: at least one pass");
  // Methods in the order of the grid, EROS + Hough (the shared bootstrap) first.
  std::vector<std::string> methods;
  for (const auto& p : tc.grid) {
    if (p.values.empty()) throw Error("baseline tuning: no values for " + p.method + "." + p.name);
    (void)detect::withParameter(start.configs, p.method, p.name, p.values.front());
    if (std::find(methods.begin(), methods.end(), p.method) == methods.end())
      methods.push_back(p.method);
  }
  std::stable_partition(methods.begin(), methods.end(),
                        [](const std::string& m) { return m == "eros-hough"; });
  std::size_t total = 0, done = 0;
  for (const auto& p : tc.grid) total += p.values.size() * std::size_t(tc.passes);
  total += methods.size();
  TuningResult out;
  out.configs = start.configs;
  for (const auto& m : methods) {
    const auto score = [&](const detect::BaselineConfigs& c, TuningTrial* trial) {
      BaselineEvalConfig cfg = start;
      cfg.methods = {m};
      cfg.configs = c;
      cfg.error_cap_px = tc.miss_penalty_px;
      const BaselineEvalResult r = evaluateBaselines(recordings, cfg, nullptr);
      const MethodResult& mr = r.methods.front();
      const double j = mr.capped_error_px;
      if (trial) {
        trial->objective_px = j;
        trial->detection_rate = mr.detection_rate;
        trial->error_px = mr.error_px.mean;
      }
      if (progress) progress(double(++done) / double(total));
      return j;
    };
    TuningTrial first{m, "(start)", 0, 0, 0, 0};
    double best = score(out.configs, &first);
    out.trials.push_back(first);
    const double initial = best;
    for (int pass = 0; pass < tc.passes; ++pass) {
      for (const auto& p : tc.grid) {
        if (p.method != m) continue;
        detect::BaselineConfigs best_c = out.configs;
        for (double v : p.values) {
          const detect::BaselineConfigs c = detect::withParameter(out.configs, m, p.name, v);
          TuningTrial trial{m, p.name, v, 0, 0, 0};
          const double j = score(c, &trial);
          out.trials.push_back(trial);
          if (j < best - 1e-9) {
            best = j;
            best_c = c;
          }
        }
        out.configs = best_c;
      }
    }
    out.objective_px.push_back({m, {initial, best}});
  }
  out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace rallies::eval
