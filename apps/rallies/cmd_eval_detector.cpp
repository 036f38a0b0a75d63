// rallies eval detector, rallies eval detector-tracking: the learned detector against the truth.
#include <fmt/format.h>

#include <fstream>
#include <iostream>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "model_loading.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/error.hpp"
#include "rallies/eval/detector_eval.hpp"
#include "rallies/eval/detector_tracking.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {
namespace fs = std::filesystem;

namespace {

struct EvalDetArgs {
  bool flip_average = false;
  std::string backend = "opencv";
  std::vector<std::string> recordings;
  std::string model;
  bool full_frame = false;
  int crop = 96;
  double jitter = 12.0;
  TimeUs period_us = 5000;
  std::size_t max_windows = 0;
  double threshold = 0.1;
  int threads = 2;
  std::uint64_t seed = 1;
  bool json = false;
  bool md = false;
  bool by_camera = false;
  bool by_recording = false;
  bool by_ball_events = false;
  bool by_direction = false;
  bool quiet = false;
  std::string windows_csv;
};

// A rate in percent, "-" when there was nothing to count.
std::string pct(double rate, std::size_t n) {
  return n ? fmt::format("{:.1f} %", 100 * rate) : std::string("-");
}

nlohmann::json ms(const eval::MeanStd& v) {
  return meanStdJson(v.mean, v.std, v.n);
}

nlohmann::json metricsJson(const eval::DetectorMetrics& m) {
  return {
      {"windows", m.windows},
      {"visible", m.visible},
      {"detected", m.detected},
      {"detection_rate", jsonIf(m.visible > 0, m.detectionRate())},
      {"error_px", ms(m.error_px)},
      {"median_error_px", jsonIf(m.detected > 0, m.median_error_px)},
      {"iou", ms(m.iou)},
      {"radius_error_px", ms(m.radius_error_px)},
      {"speed_error_px_per_ms", ms(m.speed_error_px_per_ms)},
      {"angle_error_deg", ms(m.angle_error_deg)},
      {"absent", m.absent},
      {"false_positives", m.false_positives},
      {"false_positive_rate", jsonIf(m.absent > 0, m.falsePositiveRate())},
      {"ball_free_crops", m.ball_free},
      {"ball_free_false_positives", m.ball_free_false_positives},
      {"ball_free_false_positive_rate", jsonIf(m.ball_free > 0, m.ballFreeFalsePositiveRate())}};
}

/// The speed bins of the detector evaluation's breakdown (px/ms): a ball at rest or at the top
/// of a toss, slow, and the rest.
const std::vector<double> kSpeedEdges{0.0, 0.25, 1.0, 3.0};
/// The bins of the events on the ball's path per window (--by-ball-events).
const std::vector<std::size_t> kBallEventEdges{0, 100, 200, 400, 800};
/// The direction sectors of --by-direction: right, down-right, ... (image directions, y down).
constexpr int kDirectionSectors = 8;

/// A median over `n` windows, or "-" where there are none.
std::string medianText(double median, std::size_t n) {
  return n ? fmt::format("{:+.2f}", median) : std::string("-");
}

/// The same for JSON: null where there are none.
nlohmann::json medianJson(double median, std::size_t n) {
  return jsonIf(n > 0, median);
}

nlohmann::json directionJson(const eval::DirectionBin& b) {
  return {{"min_px_per_ms", b.min_px_per_ms},
          {"max_px_per_ms", std::isfinite(b.max_px_per_ms) ? nlohmann::json(b.max_px_per_ms)
                                                           : nlohmann::json(nullptr)},
          {"direction", eval::directionName(b, kDirectionSectors)},
          {"direction_deg", b.centre_deg},
          {"visible", b.visible},
          {"detected", b.detected},
          {"error_px", ms(b.error_px)},
          {"along_px", ms(b.along_px)},
          {"across_px", ms(b.across_px)},
          {"median_centroid_along_px", medianJson(b.median_centroid_along_px, b.centroid_n)}};
}

std::string ballEventsBinName(const eval::BallEventsBin& b) {
  return b.max_events == std::numeric_limits<std::size_t>::max()
             ? fmt::format(">= {}", b.min_events)
             : fmt::format("{} to {}", b.min_events, b.max_events);
}

std::string speedRangeName(double min_px_per_ms, double max_px_per_ms) {
  return std::isfinite(max_px_per_ms) ? fmt::format("{:g} to {:g}", min_px_per_ms, max_px_per_ms)
                                      : fmt::format(">= {:g}", min_px_per_ms);
}

std::string speedBinName(const eval::SpeedBin& b) {
  return speedRangeName(b.min_px_per_ms, b.max_px_per_ms);
}

/// A bin's median offset along the motion, or "-" where no window is fast enough for one.
std::string alongText(const eval::SpeedBin& b) {
  return medianText(b.median_along_px, b.angle_error_deg.n);
}

void runEvalDetector(const EvalDetArgs& a, bool crop_given, bool jitter_given, bool seed_given) {
  prepareOutputFile(a.windows_csv, "--windows");
  // The command line first: the crop's and the period's multiples, options of the other mode.
  if (a.crop % 16 != 0)
    throw UsageError(
        fmt::format("--crop must be a multiple of 16 (the model's stride), got {}", a.crop));
  if (a.period_us % 1000 != 0)
    throw UsageError(fmt::format(
        "--period-us must be a multiple of 1000 (the labels are at 1 kHz), got {}", a.period_us));
  if (a.full_frame && (crop_given || jitter_given || seed_given))
    throw UsageError(std::string(crop_given     ? "--crop"
                                 : jitter_given ? "--jitter"
                                                : "--seed") +
                     " is for crop mode (the crops' size and placement); --full-frame runs on the "
                     "whole sensor");
  detect::Detector model = loadModel(a.model, a.backend, a.threads, a.flip_average);
  if (model.config().in_channels != 2)
    throw Error(a.model + ": recordings need a 2-channel surface model");
  const auto recs = expandRecordings(a.recordings);
  // One group per lab, in the order met.
  std::vector<std::pair<std::string, std::vector<fs::path>>> labs;
  for (const auto& r : recs) {
    const sim::RecordingInfo info = sim::readRecordingInfo(r, sim::FrameFiles::Optional);
    const std::string& lab = info.lab;
    auto it = std::find_if(labs.begin(), labs.end(), [&](const auto& g) { return g.first == lab; });
    if (it == labs.end()) {
      labs.push_back({lab, {}});
      it = labs.end() - 1;
    }
    it->second.push_back(r);
    // As train: a crop larger than a recording's sensor (a fact of the data, exit 1).
    if (!a.full_frame)
      for (const auto& cam : info.rig.cameras)
        if (cam.kind == CameraKind::Event && (a.crop > cam.width_px || a.crop > cam.height_px))
          throw Error(fmt::format("--crop {} is larger than camera {}'s {}x{} sensor in {}", a.crop,
                                  cam.name, cam.width_px, cam.height_px, r.string()));
  }
  eval::DetectorEvalConfig cfg;
  cfg.full_frame = a.full_frame;
  cfg.crop_px = a.crop;
  cfg.crop_jitter_px = a.jitter;
  cfg.period_us = a.period_us;
  cfg.max_windows_per_camera = a.max_windows;
  cfg.threshold = a.threshold;
  cfg.seed = a.seed;
  std::vector<std::pair<std::string, eval::DetectorEvalResult>> results;
  for (std::size_t g = 0; g < labs.size(); ++g) {
    Progress bar("eval detector, lab " + labs[g].first, 1.0, !a.quiet && !a.json && !a.md);
    results.emplace_back(labs[g].first, eval::evaluateDetector(model, labs[g].second, cfg,
                                                               [&](double f) { bar.update(f); }));
    bar.finish();
    // A table of no windows would read as a result.
    if (results.back().second.windows.empty())
      throw Error(fmt::format(
          "eval detector: lab {}'s recordings give no window at --period-us {} (shorter than one "
          "period, or no labelled time)",
          labs[g].first, a.period_us));
  }
  std::vector<eval::CameraDraw> draws;
  std::optional<eval::DrawFit> fit;
  std::string no_fit;  // why there is no fit (too few cameras, draws that do not vary)
  if (a.by_recording) {
    for (std::size_t g = 0; g < labs.size(); ++g) {
      auto d = eval::cameraDraws(labs[g].first, results[g].second, labs[g].second);
      draws.insert(draws.end(), d.begin(), d.end());
    }
    try {
      fit = eval::fitErrorOnDraws(draws);
    } catch (const Error& e) {
      no_fit = e.what();
    }
  }
  if (!a.windows_csv.empty()) {
    std::ofstream out(a.windows_csv);
    if (!out) throw Error(a.windows_csv + ": cannot write");
    out << "lab,camera,t_us,visible,truth_x,truth_y,truth_r,truth_vx,truth_vy,detected,x,y,r,vx,vy,"
           "confidence,crop_x0,crop_y0,events,ball_events,ball_centroid_along,ball_centroid_"
           "across\n";
    for (const auto& [lab, r] : results)
      for (const auto& w : r.windows)
        out << fmt::format(
            "{},{},{},{},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},"
            "{:.4f},{},{},{},{},{:.3f},{:.3f}\n",
            lab, w.camera, w.t_us, int(w.visible), w.truth.x_px, w.truth.y_px, w.truth.r_px,
            w.truth.vx_px_per_ms, w.truth.vy_px_per_ms, int(w.detected), w.answer.x_px,
            w.answer.y_px, w.answer.r_px, w.answer.vx_px_per_ms, w.answer.vy_px_per_ms,
            w.answer.confidence, w.crop_x0_px, w.crop_y0_px, w.events, w.ball.events,
            w.ball.centroid_along_px, w.ball.centroid_across_px);
    if (!out) throw Error(a.windows_csv + ": write failed");
  }
  if (a.json) {
    nlohmann::json j{{"model", a.model},
                     {"backend", a.backend},
                     {"flip_average", a.flip_average},
                     {"mode", a.full_frame ? "full frame" : "crop"},
                     {"crop_px", jsonIf(!a.full_frame, a.crop)},
                     {"jitter_px", jsonIf(!a.full_frame, a.jitter)},
                     {"period_us", a.period_us},
                     {"threshold", a.threshold},
                     // What else the numbers depend on: the crops' placement errors (seed),
                     // the windows taken, the recordings.
                     {"seed", jsonIf(!a.full_frame, a.seed)},
                     {"max_windows_per_camera", jsonIf(a.max_windows > 0, a.max_windows)},
                     {"threads", a.threads},
                     {"recordings", a.recordings}};
    for (const auto& [lab, r] : results) {
      nlohmann::json l = metricsJson(r.all);
      l["lab"] = lab;
      l["inference_ms_per_window"] = r.inference_ms_per_window;
      l["wall_s"] = r.wall_s;
      for (const auto& [name, m] : r.per_recording) {
        auto pj = metricsJson(m);
        pj["name"] = name;
        l["cameras"].push_back(pj);
      }
      for (const auto& b : eval::bySpeed(r.windows, kSpeedEdges))
        l["by_speed"].push_back(
            {{"min_px_per_ms", b.min_px_per_ms},
             {"max_px_per_ms", std::isfinite(b.max_px_per_ms) ? nlohmann::json(b.max_px_per_ms)
                                                              : nlohmann::json(nullptr)},
             {"visible", b.visible},
             {"detected", b.detected},
             {"detection_rate", jsonIf(b.visible > 0, b.detectionRate())},
             {"error_px", ms(b.error_px)},
             {"angle_error_deg", ms(b.angle_error_deg)},
             {"angle_n", b.angle_error_deg.n},
             {"median_along_px", medianJson(b.median_along_px, b.angle_error_deg.n)}});
      if (a.by_camera)
        for (const auto& [cam, ws] : eval::byCameraName(r.windows)) {
          nlohmann::json cj{{"camera", cam}};
          for (const auto& b : eval::bySpeed(ws, kSpeedEdges))
            cj["by_speed"].push_back(
                {{"min_px_per_ms", b.min_px_per_ms},
                 {"visible", b.visible},
                 {"detected", b.detected},
                 {"error_px", ms(b.error_px)},
                 {"median_along_px", medianJson(b.median_along_px, b.angle_error_deg.n)}});
          if (a.by_direction)
            for (const auto& b : eval::byDirection(ws, kSpeedEdges, kDirectionSectors))
              cj["by_direction"].push_back(directionJson(b));
          l["by_camera"].push_back(cj);
        }
      if (a.by_ball_events)
        for (const auto& b : eval::byBallEvents(r.windows, kSpeedEdges, kBallEventEdges))
          l["by_ball_events"].push_back(
              {{"min_px_per_ms", b.min_px_per_ms},
               {"max_px_per_ms", std::isfinite(b.max_px_per_ms) ? nlohmann::json(b.max_px_per_ms)
                                                                : nlohmann::json(nullptr)},
               {"min_events", b.min_events},
               {"max_events", b.max_events == std::numeric_limits<std::size_t>::max()
                                  ? nlohmann::json(nullptr)
                                  : nlohmann::json(b.max_events)},
               {"visible", b.visible},
               {"detected", b.detected},
               {"error_px", ms(b.error_px)},
               {"median_along_px", medianJson(b.median_along_px, b.along_n)},
               {"median_centroid_along_px", medianJson(b.median_centroid_along_px, b.centroid_n)}});
      if (a.by_direction)
        for (const auto& b : eval::byDirection(r.windows, kSpeedEdges, kDirectionSectors))
          l["by_direction"].push_back(directionJson(b));
      j["labs"].push_back(l);
    }
    if (a.by_recording) {
      j["by_recording"] = nlohmann::json::array();
      for (const auto& d : draws)
        j["by_recording"].push_back({{"lab", d.lab},
                                     {"camera", d.camera},
                                     {"visible", d.metrics.visible},
                                     {"detected", d.metrics.detected},
                                     {"error_px", ms(d.metrics.error_px)},
                                     {"contrast", d.contrast},
                                     {"cutoff_hz", d.cutoff_hz},
                                     {"lag_ms", d.lagMs()},
                                     {"refractory_us", d.refractory_us},
                                     {"shot_noise_hz", d.shot_noise_hz}});
      if (fit) {
        nlohmann::json fj{
            {"reference_lab", fit->reference_lab}, {"cameras", fit->cameras}, {"r2", fit->r2}};
        for (const auto& t : fit->terms)
          fj["terms"].push_back(
              {{"name", t.name}, {"coefficient", t.coefficient}, {"std_error", t.std_error}});
        j["draw_fit"] = fj;
      } else {
        j["draw_fit"] = nullptr;
        j["draw_fit_error"] = no_fit;
      }
    }
    emitJson(j);
    return;
  }
  const auto pm = [](const eval::MeanStd& v, int digits) {
    return meanPm(v.mean, v.std, v.n, digits);
  };
  const auto signedPm = [](const eval::MeanStd& v) { return meanPm(v.mean, v.std, v.n, 2, true); };
  if (a.md) {
    std::cout << "| lab | windows (ball visible / not) | error (px) | IoU | detection | "
                 "velocity magnitude error (px/ms) | velocity angle error (deg) | radius error "
                 "(px) | false positives (no visible ball / crops away from it) |\n"
                 "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& [lab, r] : results) {
      const auto& m = r.all;
      std::cout << fmt::format(
          "| {} | {} / {} | {} | {} | {} | {} | {} | {} | {} / {} |\n", lab, m.visible, m.absent,
          pm(m.error_px, 2), pm(m.iou, 2), pct(m.detectionRate(), m.visible),
          pm(m.speed_error_px_per_ms, 2), pm(m.angle_error_deg, 1), pm(m.radius_error_px, 2),
          m.absent ? fmt::format("{:.1f} %", 100 * m.falsePositiveRate()) : std::string("-"),
          m.ball_free
              ? fmt::format("{:.1f} % of {}", 100 * m.ballFreeFalsePositiveRate(), m.ball_free)
              : std::string("-"));
    }
    std::cout << "| paper, lab A | | 0.75 | 0.79 | - | 0.93 | 12.37 | | |\n"
                 "| paper, lab B (unseen) | | 0.76 | 0.81 | - | 0.95 | 12.18 | | |\n\n";
    std::cout << "| lab | true image speed (px/ms) | windows | detection | error (px) | "
                 "velocity angle error (deg) | offset along the motion (px, median) |\n"
                 "|---|---|---|---|---|---|---|\n";
    for (const auto& [lab, r] : results)
      for (const auto& b : eval::bySpeed(r.windows, kSpeedEdges))
        std::cout << fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", lab, speedBinName(b),
                                 b.visible, pct(b.detectionRate(), b.visible), pm(b.error_px, 2),
                                 pm(b.angle_error_deg, 1), alongText(b));
    if (a.by_camera) {
      std::cout
          << "\n| lab | camera | true image speed (px/ms) | windows | detection | error (px) | "
             "velocity angle error (deg) | offset along the motion (px, median) |\n"
             "|---|---|---|---|---|---|---|---|\n";
      for (const auto& [lab, r] : results)
        for (const auto& [cam, bins] : eval::bySpeedPerCamera(r.windows, kSpeedEdges))
          for (const auto& b : bins)
            std::cout << fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", lab, cam,
                                     speedBinName(b), b.visible, pct(b.detectionRate(), b.visible),
                                     pm(b.error_px, 2), pm(b.angle_error_deg, 1), alongText(b));
    }
    if (a.by_ball_events) {
      std::cout << "\n| lab | true image speed (px/ms) | events on the ball's path | windows | "
                   "detection | error (px) | offset along the motion (px, median) | path events' "
                   "centroid along the motion (px, median) |\n"
                   "|---|---|---|---|---|---|---|---|\n";
      for (const auto& [lab, r] : results)
        for (const auto& b : eval::byBallEvents(r.windows, kSpeedEdges, kBallEventEdges))
          std::cout << fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", lab,
                                   speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                                   ballEventsBinName(b), b.visible,
                                   pct(b.detectionRate(), b.visible), pm(b.error_px, 2),
                                   medianText(b.median_along_px, b.along_n),
                                   medianText(b.median_centroid_along_px, b.centroid_n));
    }
    if (a.by_direction) {
      std::cout << "\n| lab | true image speed (px/ms) | direction of motion (image) | windows | "
                   "detection | error (px) | offset along the motion (px, mean +- std) | offset "
                   "across it, to its right (px) | path events' centroid along the motion (px, "
                   "median) |\n"
                   "|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& [lab, r] : results)
        for (const auto& b : eval::byDirection(r.windows, kSpeedEdges, kDirectionSectors))
          std::cout << fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", lab,
                                   speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                                   eval::directionName(b, kDirectionSectors), b.visible,
                                   pct(b.detectionRate(), b.visible), pm(b.error_px, 2),
                                   signedPm(b.along_px), signedPm(b.across_px),
                                   medianText(b.median_centroid_along_px, b.centroid_n));
      if (a.by_camera) {
        std::cout << "\n| lab | camera | true image speed (px/ms) | direction of motion (image) | "
                     "windows | detection | error (px) | offset along the motion (px, mean +- "
                     "std) | offset across it, to its right (px) |\n"
                     "|---|---|---|---|---|---|---|---|---|\n";
        for (const auto& [lab, r] : results)
          for (const auto& [cam, ws] : eval::byCameraName(r.windows))
            for (const auto& b : eval::byDirection(ws, kSpeedEdges, kDirectionSectors))
              std::cout << fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", lab, cam,
                                       speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                                       eval::directionName(b, kDirectionSectors), b.visible,
                                       pct(b.detectionRate(), b.visible), pm(b.error_px, 2),
                                       signedPm(b.along_px), signedPm(b.across_px));
      }
    }
    if (a.by_recording) {
      std::cout << "\n| lab | recording / camera | windows (ball visible) | detection | error (px) "
                   "| contrast | cut-off (Hz) | lag (ms) | refractory (us) | shot noise (Hz) |\n"
                   "|---|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& d : draws)
        std::cout << fmt::format(
            "| {} | {} | {} | {} | {} | {:.2f} | {:.0f} | {:.2f} | {:.0f} | {:.2f} |\n", d.lab,
            d.camera, d.metrics.visible, pct(d.metrics.detectionRate(), d.metrics.visible),
            pm(d.metrics.error_px, 2), d.contrast, d.cutoff_hz, d.lagMs(), d.refractory_us,
            d.shot_noise_hz);
      if (!fit) {
        std::cout << "\nNo fit: " << no_fit << "\n";
        return;
      }
      std::cout << fmt::format(
          "\nError fitted on the draws ({} cameras, weighted by detected windows, R^2 = {:.2f}; "
          "lab terms against lab {}):\n\n| term | coefficient | standard error |\n|---|---|---|\n",
          fit->cameras, fit->r2, fit->reference_lab);
      for (const auto& t : fit->terms)
        std::cout << fmt::format("| {} | {:+.3f} | {:.3f} |\n", t.name, t.coefficient, t.std_error);
    }
    return;
  }
  for (const auto& [lab, r] : results) {
    std::cout << fmt::format(
        "lab {}: {} windows, {} ms inference per window, {:.1f} s in all\n", lab, r.all.windows,
        r.all.windows ? fmt::format("{:.2f}", r.inference_ms_per_window) : "-", r.wall_s);
    Table t({"camera", "visible", "detection", "error (px)", "IoU", "speed error (px/ms)",
             "angle error (deg)", "absent", "false positives", "ball-free crops: FP"});
    auto rows = r.per_recording;
    rows.emplace_back("all", r.all);
    for (const auto& [name, m] : rows)
      t.row({name, std::to_string(m.visible), pct(m.detectionRate(), m.visible), pm(m.error_px, 2),
             pm(m.iou, 2), pm(m.speed_error_px_per_ms, 2), pm(m.angle_error_deg, 1),
             std::to_string(m.absent), pct(m.falsePositiveRate(), m.absent),
             m.ball_free
                 ? fmt::format("{:.1f} % of {}", 100 * m.ballFreeFalsePositiveRate(), m.ball_free)
                 : std::string("-")});
    std::cout << t.str() << "\n";
    Table ts({"true image speed (px/ms)", "visible", "detection", "error (px)", "angle error (deg)",
              "along the motion (px, median)"});
    for (const auto& b : eval::bySpeed(r.windows, kSpeedEdges))
      ts.row({speedBinName(b), std::to_string(b.visible), pct(b.detectionRate(), b.visible),
              pm(b.error_px, 2), pm(b.angle_error_deg, 1), alongText(b)});
    std::cout << ts.str() << "\n";
    if (a.by_camera) {
      Table tc({"camera", "true image speed (px/ms)", "visible", "detection", "error (px)",
                "angle error (deg)", "along the motion (px, median)"});
      for (const auto& [cam, bins] : eval::bySpeedPerCamera(r.windows, kSpeedEdges))
        for (const auto& b : bins)
          tc.row({cam, speedBinName(b), std::to_string(b.visible),
                  pct(b.detectionRate(), b.visible), pm(b.error_px, 2), pm(b.angle_error_deg, 1),
                  alongText(b)});
      std::cout << tc.str() << "\n";
    }
    if (a.by_ball_events) {
      Table tb({"true image speed (px/ms)", "events on the ball's path", "visible", "detection",
                "error (px)", "along the motion (px, median)", "events' centroid along (px)"});
      for (const auto& b : eval::byBallEvents(r.windows, kSpeedEdges, kBallEventEdges))
        tb.row({speedRangeName(b.min_px_per_ms, b.max_px_per_ms), ballEventsBinName(b),
                std::to_string(b.visible), pct(b.detectionRate(), b.visible), pm(b.error_px, 2),
                medianText(b.median_along_px, b.along_n),
                medianText(b.median_centroid_along_px, b.centroid_n)});
      std::cout << tb.str() << "\n";
    }
    if (a.by_direction) {
      Table tr({"true image speed (px/ms)", "direction (image)", "visible", "detection",
                "error (px)", "along the motion (px)", "across, to its right (px)",
                "events' centroid along (px)"});
      for (const auto& b : eval::byDirection(r.windows, kSpeedEdges, kDirectionSectors))
        tr.row({speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                eval::directionName(b, kDirectionSectors), std::to_string(b.visible),
                pct(b.detectionRate(), b.visible), pm(b.error_px, 2), signedPm(b.along_px),
                signedPm(b.across_px), medianText(b.median_centroid_along_px, b.centroid_n)});
      std::cout << tr.str() << "\n";
      if (a.by_camera) {
        Table tcd({"camera", "true image speed (px/ms)", "direction (image)", "visible",
                   "detection", "error (px)", "along the motion (px)",
                   "across, to its right (px)"});
        for (const auto& [cam, ws] : eval::byCameraName(r.windows))
          for (const auto& b : eval::byDirection(ws, kSpeedEdges, kDirectionSectors))
            tcd.row({cam, speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                     eval::directionName(b, kDirectionSectors), std::to_string(b.visible),
                     pct(b.detectionRate(), b.visible), pm(b.error_px, 2), signedPm(b.along_px),
                     signedPm(b.across_px)});
        std::cout << tcd.str() << "\n";
      }
    }
  }
  if (a.by_recording) {
    Table td({"lab", "recording / camera", "visible", "detection", "error (px)", "contrast",
              "cut-off (Hz)", "lag (ms)", "refractory (us)", "shot noise (Hz)"});
    for (const auto& d : draws)
      td.row({d.lab, d.camera, std::to_string(d.metrics.visible),
              pct(d.metrics.detectionRate(), d.metrics.visible), pm(d.metrics.error_px, 2),
              fmt::format("{:.2f}", d.contrast), fmt::format("{:.0f}", d.cutoff_hz),
              fmt::format("{:.2f}", d.lagMs()), fmt::format("{:.0f}", d.refractory_us),
              fmt::format("{:.2f}", d.shot_noise_hz)});
    std::cout << "every recording's cameras and the sensor parameters they were simulated with\n"
              << td.str() << "\n";
    if (!fit) {
      std::cout << "no fit: " << no_fit << "\n";
      return;
    }
    Table tf({"term", "coefficient", "standard error"});
    for (const auto& t : fit->terms)
      tf.row({t.name, fmt::format("{:+.3f}", t.coefficient), fmt::format("{:.3f}", t.std_error)});
    std::cout << fmt::format(
                     "mean error per camera fitted on the draws ({} cameras, weighted by detected "
                     "windows, R^2 = {:.2f}; lab terms against lab {})\n",
                     fit->cameras, fit->r2, fit->reference_lab)
              << tf.str() << "\n";
  }
}

struct DetTrackArgs {
  bool flip_average = false;
  std::string backend = "opencv";
  std::vector<std::string> recordings;
  std::string model;
  std::string placement = "truth";
  std::string physics;
  int threads = 2;
  bool json = false;
};

void runDetectorTracking(const DetTrackArgs& a) {
  detect::Detector model = loadModel(a.model, a.backend, a.threads, a.flip_average);
  if (model.config().in_channels != 2)
    throw Error(a.model + ": recordings need a 2-channel surface model");
  const auto recs = expandRecordings(a.recordings);
  eval::DetectorTrackingConfig cfg;
  cfg.placement = eval::parseCropPlacement(a.placement);
  if (!a.physics.empty()) cfg.environment = physics::loadEnvironment(a.physics);
  nlohmann::json j{{"model", a.model},
                   {"backend", a.backend},
                   {"flip_average", a.flip_average},
                   {"period_us", cfg.period_us},
                   {"placement", toString(cfg.placement)}};
  // In the closed loop (crops where the tracker predicts the ball) also how often it searched the
  // whole sensor and the ticks it had lost the ball.
  const bool closed_loop = cfg.placement == eval::CropPlacement::Tracker;
  std::vector<std::string> head{"recording",
                                "ticks",
                                "measured",
                                "3D position (mm)",
                                "median (mm)",
                                "3D velocity (m/s)",
                                "tracked position (mm)",
                                "tracked velocity (m/s)"};
  if (closed_loop) {
    head.emplace_back("full-frame searches");
    head.emplace_back("lost ticks");
  }
  Table t(head);
  for (const auto& r : recs) {
    const auto res = eval::evaluateDetectorTracking(model, r, cfg);
    j["recordings"].push_back(
        {{"path", r.string()},
         {"ticks", res.ticks},
         {"measured", res.measured},
         {"with_velocity", res.with_velocity},
         {"position_error_mm", ms(res.position_error_mm)},
         {"median_position_error_mm", jsonIf(res.measured > 0, res.median_position_error_mm)},
         {"velocity_error_mps", ms(res.velocity_error_mps)},
         {"tracked_position_error_mm", ms(res.tracked_position_error_mm)},
         {"tracked_velocity_error_mps", ms(res.tracked_velocity_error_mps)},
         {"segments", res.segments},
         {"searches", res.searches},
         {"lost_ticks", res.lost_ticks}});
    const auto pm = [](const eval::MeanStd& v, int d) { return meanPm(v.mean, v.std, v.n, d); };
    if (res.measured == 0 && !a.json)
      std::cerr << fmt::format(
          "note: {}: no tick was measured (a 3D measurement needs the ball in at least two event "
          "cameras; the recording has {})\n",
          r.string(), sim::readRecordingInfo(r, sim::FrameFiles::Optional).event_files.size());
    std::vector<std::string> row{
        r.string(),
        std::to_string(res.ticks),
        std::to_string(res.measured),
        pm(res.position_error_mm, 1),
        res.measured ? fmt::format("{:.1f}", res.median_position_error_mm) : "-",
        pm(res.velocity_error_mps, 2),
        pm(res.tracked_position_error_mm, 1),
        pm(res.tracked_velocity_error_mps, 2)};
    if (closed_loop) {
      row.push_back(std::to_string(res.searches));
      row.push_back(std::to_string(res.lost_ticks));
    }
    t.row(row);
  }
  if (a.json) {
    emitJson(j);
    return;
  }
  std::cout << t.str();
}

}  // namespace

void addEvalDetectorCommands(CLI::App& eval) {
  auto a = std::make_shared<EvalDetArgs>();
  auto* c =
      eval.add_subcommand("detector", "The detector against the recordings' exact truth (Table V)");
  c->add_option("recordings", a->recordings, "Recordings or data-set folders")->required();
  c->add_option("--model", a->model, "Model file")->required();
  c->add_flag("--full-frame", a->full_frame, "Full-frame inference (default: crops)");
  auto* crop_opt = c->add_option("--crop", a->crop, "Crop size (px, multiple of 16)")
                       ->check(CLI::Range(16, 2048))
                       ->capture_default_str();
  auto* jitter_opt = c->add_option("--jitter", a->jitter, "Crop placement error per axis (px)")
                         ->check(CLI::Range(0.0, 1000.0))
                         ->capture_default_str();
  c->add_option("--period-us", a->period_us, "Window spacing (us, multiple of 1000)")
      ->check(CLI::Range(1000, 1000000))
      ->capture_default_str();
  addWholeNumberOption(c, "--max-windows", a->max_windows,
                       "At most this many windows per camera (0: all)");
  addThresholdOption(c, a->threshold);
  addThreadsOption(c, a->threads);
  addBackendOption(c, a->backend);
  addFlipAverageOption(c, a->flip_average);
  auto* seed_opt = addWholeNumberOption(c, "--seed", a->seed, "Seed of the crop placement errors");
  c->add_flag("--json", a->json, "Print JSON");
  c->add_flag("--md", a->md, "Print the markdown table of docs/results.md");
  c->add_flag("--by-camera", a->by_camera,
              "Also split the speed bins by camera name (over recordings)");
  c->add_flag("--by-recording", a->by_recording,
              "Also list every recording's cameras with the sensor parameters they were "
              "simulated with, and fit the error on the lab, the contrast and the pixel lag");
  c->add_flag("--by-ball-events", a->by_ball_events,
              "Also split the speed bins by the events on the ball's path in the window");
  c->add_flag("--by-direction", a->by_direction,
              "Also split the speed bins by the direction of the ball's image motion (8 "
              "sectors), with the answers' offsets along and across it (per camera too with "
              "--by-camera)");
  c->add_flag("--quiet", a->quiet, "No progress bar");
  c->add_option("--windows", a->windows_csv,
                "Write every window (truth, answer, detected) to this CSV file");
  c->callback([a, crop_opt, jitter_opt, seed_opt] {
    runEvalDetector(*a, crop_opt->count() > 0, jitter_opt->count() > 0, seed_opt->count() > 0);
  });

  auto dt = std::make_shared<DetTrackArgs>();
  auto* dtc = eval.add_subcommand(
      "detector-tracking",
      "3D measurements from the detector in every event camera, triangulated, and the tracker on "
      "them, against the truth");
  dtc->add_option("recordings", dt->recordings, "Recordings or data-set folders")->required();
  dtc->add_option("--model", dt->model, "Model file")->required();
  dtc->add_option("--placement", dt->placement,
                  "Crops around the true ball plus an error (truth) or where the tracker "
                  "predicts it, with full-frame searches when lost (tracker)")
      ->check(CLI::IsMember({"truth", "tracker"}))
      ->capture_default_str();
  dtc->add_option(
         "--physics", dt->physics,
         "Physics YAML the recordings were simulated with (default: the calibrated constants)")
      ->check(CLI::ExistingFile);
  addThreadsOption(dtc, dt->threads);
  addBackendOption(dtc, dt->backend);
  addFlipAverageOption(dtc, dt->flip_average);
  dtc->add_flag("--json", dt->json, "Print JSON");
  dtc->callback([dt] { runDetectorTracking(*dt); });
}

}  // namespace rallies::cli
