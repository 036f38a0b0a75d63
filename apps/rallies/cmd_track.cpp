// rallies track: the 3D track of a recording from its cameras' detections (`rallies detect
// --json`), with the next-bounce predictions, scored against the truth when the recording has one.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/truth.hpp"
#include "rallies/track/offline.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::cli {
namespace {
namespace fs = std::filesystem;

struct TrackArgs {
  std::string recording;  // a recording folder, or empty with `rig`
  std::string rig;        // a rig file, for detections of cameras recorded outside the simulator
  std::vector<std::string> detections;
  std::string physics;
  std::string png;
  std::vector<double> horizons_ms{50, 100};
  bool json = false;
};

// A prediction of one true bounce made `horizon` before it.
struct BounceScore {
  TimeUs t_us = 0;
  Vec3 p_m = Vec3::Zero();
  std::vector<std::optional<track::TrackPoint>> at;  // per horizon
};

void drawTopView(const std::vector<track::TrackPoint>& pts, const std::vector<BounceScore>& scores,
                 const std::vector<double>& horizons_ms, const std::string& file) {
  const TableGeometry table;
  const double hx = table.length_m / 2 + 0.6, hy = table.width_m / 2 + 0.4;
  viz::Canvas c(1000, 640);
  const viz::PlotFrame f(70, 50, 880, 520, -hx, hx, -hy, hy);
  f.drawAxes(c, "x (m, along the table)", "y (m)",
             "measured track (grey), true bounces (black), predicted bounces (colour by horizon)");
  c.rect(f.toPx(-table.length_m / 2, -table.width_m / 2),
         f.toPx(table.length_m / 2, table.width_m / 2), viz::colors::kBlue, 2);
  c.line(f.toPx(0, -table.width_m / 2 - 0.15), f.toPx(0, table.width_m / 2 + 0.15),
         viz::colors::kGrey, 2);
  for (const auto& p : pts)
    if (p.measurement)
      c.circle(f.toPx(p.measurement->p_m.x(), p.measurement->p_m.y()), 1.5, viz::colors::kGrey, -1);
  for (const auto& s : scores) {
    const Vec2 truth = f.toPx(s.p_m.x(), s.p_m.y());
    for (std::size_t h = 0; h < s.at.size(); ++h) {
      if (!s.at[h] || !s.at[h]->bounce) continue;
      const Vec2 q = f.toPx(s.at[h]->bounce->p_m.x(), s.at[h]->bounce->p_m.y());
      c.line(truth, q, viz::palette(h), 1);
      c.circle(q, 4, viz::palette(h), 2);
    }
    c.circle(truth, 5, viz::colors::kBlack, -1);
  }
  for (std::size_t h = 0; h < horizons_ms.size(); ++h)
    c.text(Vec2(90, 80 + 18 * double(h)), fmt::format("{:g} ms ahead", horizons_ms[h]),
           viz::palette(h));
  c.savePng(file);
}

void run(const TrackArgs& a) {
  if (a.recording.empty() == a.rig.empty())
    throw Error(a.recording.empty()
                    ? "give a recording folder or --rig RIG.yaml (the cameras' calibration)"
                    : "give a recording folder or --rig, not both (a recording has its own rig)");
  const Rig rig = a.rig.empty() ? sim::readRecordingInfo(a.recording, sim::FrameFiles::Optional).rig
                                : loadRig(a.rig);
  if (a.detections.size() < 2) throw Error("--detections needs the files of at least two cameras");
  std::vector<CameraModel> cams;
  std::map<TimeUs, std::vector<track::CameraDetection>> by_time;
  for (const auto& file : a.detections) {
    const DetectionsFile cd = readDetectionsFile(file);
    for (const auto& c : cams)
      if (c.name == cd.camera) throw Error(file + ": camera " + cd.camera + " given twice");
    try {
      cams.push_back(rig.camera(cd.camera));
    } catch (const Error& e) {
      throw Error(file + ": " + e.what() + " (`rallies detect --camera` sets the name)");
    }
    for (const detect::Detection& d : cd.detections) {
      track::CameraDetection m;
      m.camera = cams.size() - 1;
      m.uv_px = Vec2(d.x_px, d.y_px);
      m.velocity_px_per_ms = Vec2(d.vx_px_per_ms, d.vy_px_per_ms);
      m.confidence = d.confidence;
      by_time[d.t_us].push_back(m);
    }
  }
  std::vector<track::TimedDetections> steps;
  for (auto& [t, d] : by_time) steps.push_back({double(t) * 1e-6, std::move(d)});
  const physics::Environment env =
      a.physics.empty() ? physics::Environment{} : physics::loadEnvironment(a.physics);
  const auto pts = track::trackDetections(cams, steps, env);

  // Against the truth's table bounces, when the recording has one: the prediction of the last
  // step at least `horizon` before each bounce that updated the filter, after the flight's start.
  std::vector<BounceScore> scores;
  const bool has_truth = !a.recording.empty() && fs::exists(fs::path(a.recording) / "truth.h5");
  if (has_truth && !pts.empty()) {
    const auto contacts = sim::readTruthContacts(a.recording);
    for (std::size_t k = 1; k < contacts.size(); ++k) {
      const auto& c = contacts[k];
      if (c.type != physics::ContactType::Table) continue;
      const double tb = double(c.t_us) * 1e-6, t_prev = double(contacts[k - 1].t_us) * 1e-6;
      if (tb < pts.front().t_s || tb > pts.back().t_s) continue;
      BounceScore s{c.t_us, c.p_m, {}};
      for (double h : a.horizons_ms) {
        std::optional<track::TrackPoint> best;
        for (const auto& p : pts) {
          if (p.t_s > tb - h * 1e-3 + 1e-9) break;
          if (p.t_s <= t_prev || !p.bounce || !p.measurement) continue;
          if (p.accepted != track::Accepted::Updated && p.accepted != track::Accepted::Initialised)
            continue;
          best = p;
        }
        if (best && tb - best->t_s > h * 1e-3 + 0.02) best.reset();  // stale: lost before it
        s.at.push_back(best);
      }
      scores.push_back(std::move(s));
    }
  }
  if (!a.png.empty()) drawTopView(pts, scores, a.horizons_ms, a.png);

  std::size_t measured = 0;
  for (const auto& p : pts) measured += p.measurement.has_value();
  const int segments = pts.empty() ? 0 : pts.back().segment;
  const auto v3 = [](const Vec3& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  if (a.json) {
    nlohmann::json j{
        {"recording", a.recording.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.recording)},
        {"rig", a.rig.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.rig)},
        {"steps", pts.size()},
        {"measured", measured},
        {"segments", segments}};
    for (const auto& c : cams) j["cameras"].push_back(c.name);
    j["track"] = nlohmann::json::array();
    for (const auto& p : pts) {
      nlohmann::json r{{"t_s", p.t_s}, {"segment", p.segment}};
      if (p.measurement) r["measured_p_m"] = v3(p.measurement->p_m);
      if (p.estimate) {
        r["p_m"] = v3(p.estimate->state.p_m);
        r["v_mps"] = v3(p.estimate->state.v_mps);
        r["w_radps"] = v3(p.estimate->state.w_radps);
      }
      if (p.bounce) r["next_bounce"] = {{"t_s", p.bounce->t_s}, {"p_m", v3(p.bounce->p_m)}};
      j["track"].push_back(r);
    }
    for (const auto& s : scores) {
      nlohmann::json b{{"t_s", double(s.t_us) * 1e-6}, {"p_m", v3(s.p_m)}};
      for (std::size_t h = 0; h < s.at.size(); ++h) {
        nlohmann::json ph{{"horizon_ms", a.horizons_ms[h]}};
        if (s.at[h]) {
          ph["predicted_at_s"] = s.at[h]->t_s;
          ph["t_s"] = s.at[h]->bounce->t_s;
          ph["p_m"] = v3(s.at[h]->bounce->p_m);
          ph["error_m"] = (s.at[h]->bounce->p_m - s.p_m).norm();
          ph["dt_ms"] = (s.at[h]->bounce->t_s - double(s.t_us) * 1e-6) * 1e3;
        }
        b["predictions"].push_back(ph);
      }
      j["true_bounces"].push_back(b);
    }
    emitJson(j);
    return;
  }
  std::cout << fmt::format("{} steps, {} with a 3D measurement, {} segments ({} cameras)\n",
                           pts.size(), measured, segments, cams.size());
  if (!has_truth) return;
  std::vector<std::string> header{"true bounce t (s)", "x, y (m)"};
  for (double h : a.horizons_ms) header.push_back(fmt::format("{:g} ms ahead: error, dt", h));
  Table t(header);
  for (const auto& s : scores) {
    std::vector<std::string> row{fmt::format("{:.3f}", double(s.t_us) * 1e-6),
                                 fmt::format("{:+.3f}, {:+.3f}", s.p_m.x(), s.p_m.y())};
    for (const auto& p : s.at)
      row.push_back(p ? fmt::format("{:.1f} cm, {:+.1f} ms", 100 * (p->bounce->p_m - s.p_m).norm(),
                                    (p->bounce->t_s - double(s.t_us) * 1e-6) * 1e3)
                      : std::string("-"));
    t.row(row);
  }
  std::cout << "\n" << t.str();
}

}  // namespace

void addTrackCommand(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  auto* c = app.add_subcommand("track",
                               "3D track and bounce predictions from two or more cameras' "
                               "detections (rallies detect --json), with a recording's rig or "
                               "a rig file");
  c->add_option("recording", a->recording, "Recording folder (or give --rig)")
      ->check(CLI::ExistingDirectory);
  c->add_option("--rig", a->rig,
                "Rig file of the cameras (docs/formats.md), instead of a recording folder: for "
                "detections of cameras recorded outside the simulator")
      ->check(CLI::ExistingFile);
  c->add_option("--detections", a->detections,
                "Detection files of two or more cameras (rallies detect --json)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--physics", a->physics, "Physics YAML (default: the calibrated constants)")
      ->check(CLI::ExistingFile);
  c->add_option("--horizons-ms", a->horizons_ms,
                "With truth: score the predictions made this long before each bounce")
      ->check(CLI::Range(0.0, 2000.0))
      ->capture_default_str();
  c->add_option("--png", a->png, "Write a top view of the predicted and true bounce points")
      ->check(pngName());
  c->add_flag("--json", a->json, "Print the track and predictions as JSON");
  c->callback([a] { run(*a); });
}

}  // namespace rallies::cli
