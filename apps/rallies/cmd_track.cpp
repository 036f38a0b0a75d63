// rallies track: the 3D track of a recording from its cameras' detections (`rallies detect
// --json`), with the next-bounce predictions, scored against the truth when the recording has one.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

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

// The predictions of one bounce made `horizon` before it: a true bounce (a recording with truth),
// or, without truth, the bounce as its last prediction before it gives it.
struct BounceScore {
  TimeUs t_us = 0;
  Vec3 p_m = Vec3::Zero();
  std::vector<std::optional<track::TrackPoint>> at;  // per horizon
};

// A step whose prediction counts: measured, and its measurement updated (or started) the filter.
bool predicts(const track::TrackPoint& p) {
  return p.bounce && p.measurement &&
         (p.accepted == track::Accepted::Updated || p.accepted == track::Accepted::Initialised);
}

// For each horizon, the prediction of the last counted step at least `horizon` before the bounce
// at `tb` and after `t_from` (none when that step is more than 20 ms older: the ball was lost).
// A step whose predicted bounce lies at or after `t_to` predicts a later bounce, not this one (a
// filter that has already bounced, a few ms before the true bounce), and does not count.
std::vector<std::optional<track::TrackPoint>> predictionsBefore(
    const std::vector<track::TrackPoint>& pts, double tb, double t_from, double t_to,
    const std::vector<double>& horizons_ms) {
  std::vector<std::optional<track::TrackPoint>> out;
  for (double h : horizons_ms) {
    std::optional<track::TrackPoint> best;
    for (const auto& p : pts) {
      if (p.t_s > tb - h * 1e-3 + 1e-9) break;
      if (p.t_s > t_from && predicts(p) && p.bounce->t_s < t_to) best = p;
    }
    if (best && tb - best->t_s > h * 1e-3 + 0.02) best.reset();
    out.push_back(best);
  }
  return out;
}

// Without truth: the bounces the track reached. Consecutive counted predictions of one segment
// within 50 ms of each other are of one bounce; a bounce counts when its last prediction came
// at most 20 ms before it (the track followed the ball to it), and is the one that prediction
// gives.
// The track's times are seconds after `origin_us`.
std::vector<BounceScore> predictedBounces(const std::vector<track::TrackPoint>& pts,
                                          const std::vector<double>& horizons_ms,
                                          TimeUs origin_us) {
  std::vector<BounceScore> out;
  std::optional<track::TrackPoint> last;  // the current group's last prediction
  double group_start = -1e300, prev_end = -1e300;
  const auto close = [&] {
    if (last && last->bounce->t_s - last->t_s <= 0.02) {
      BounceScore b{
          origin_us + TimeUs(std::llround(last->bounce->t_s * 1e6)), last->bounce->p_m, {}};
      // The group's predictions lie within 50 ms of each other: one further is of another.
      b.at = predictionsBefore(pts, last->bounce->t_s, std::max(group_start, prev_end) - 1e-9,
                               last->bounce->t_s + 0.05, horizons_ms);
      prev_end = last->bounce->t_s;
      out.push_back(std::move(b));
    }
    last.reset();
  };
  for (const auto& p : pts) {
    if (!predicts(p)) continue;
    if (last && (p.segment != last->segment || std::abs(p.bounce->t_s - last->bounce->t_s) > 0.05))
      close();
    if (!last) group_start = p.t_s;
    last = p;
  }
  close();
  return out;
}

// The picture's colours (viz::palette) tell this many horizons apart.
constexpr std::size_t kPictureHorizons = 10;

void drawTopView(const std::vector<track::TrackPoint>& pts, const std::vector<BounceScore>& scores,
                 bool has_truth, const std::vector<double>& horizons_ms, const std::string& file) {
  const TableGeometry table;
  const double hx = table.length_m / 2 + 0.6, hy = table.width_m / 2 + 0.4;
  viz::Canvas c(1000, 690);
  const viz::PlotFrame f(70, 70, 880, 520, -hx, hx, -hy, hy);
  f.drawAxes(c, "x (m, along the table)", "y (m)",
             has_truth ? "from above: table and net (blue), measured track (grey), true bounces "
                         "(black), predictions"
                       : "from above: table and net (blue), measured track (grey), bounces as "
                         "last predicted (black), predictions");
  // Only what lies inside the frame is drawn (a ball flies beyond it, to the floor).
  const auto inside = [&](const Vec3& p) { return std::abs(p.x()) <= hx && std::abs(p.y()) <= hy; };
  c.rect(f.toPx(-table.length_m / 2, -table.width_m / 2),
         f.toPx(table.length_m / 2, table.width_m / 2), viz::colors::kBlue, 2);
  // The table in blue, its net dashed (the track is grey).
  for (double y = -table.width_m / 2 - 0.15; y < table.width_m / 2 + 0.15; y += 0.08)
    c.line(f.toPx(0, y), f.toPx(0, std::min(y + 0.04, table.width_m / 2 + 0.15)),
           viz::colors::kBlue, 2);
  for (const auto& p : pts)
    if (p.measurement && inside(p.measurement->p_m))
      c.circle(f.toPx(p.measurement->p_m.x(), p.measurement->p_m.y()), 1.5, viz::colors::kGrey, -1);
  for (const auto& s : scores) {
    if (!inside(s.p_m)) continue;
    const Vec2 truth = f.toPx(s.p_m.x(), s.p_m.y());
    for (std::size_t h = 0; h < s.at.size(); ++h) {
      if (!s.at[h] || !s.at[h]->bounce || !inside(s.at[h]->bounce->p_m)) continue;
      const Vec2 q = f.toPx(s.at[h]->bounce->p_m.x(), s.at[h]->bounce->p_m.y());
      c.line(truth, q, viz::palette(h), 1);
      c.circle(q, 4, viz::palette(h), 2);
    }
    c.circle(truth, 5, viz::colors::kBlack, -1);
  }
  // The legend below the frame, where it hides nothing.
  double x = 70;
  c.text(Vec2(x, 670), "predicted ahead by:", viz::colors::kBlack, 0.45);
  x += 160;
  for (std::size_t h = 0; h < horizons_ms.size(); ++h) {
    c.circle(Vec2(x, 666), 4, viz::palette(h), 2);
    c.text(Vec2(x + 9, 670), fmt::format("{:g} ms", horizons_ms[h]), viz::palette(h), 0.45);
    x += 76;
  }
  c.savePng(file);
}

void run(const TrackArgs& a) {
  prepareOutputFile(a.png, "--png");
  if (a.recording.empty() == a.rig.empty())
    throw UsageError(
        a.recording.empty()
            ? "give a recording folder or --rig RIG.yaml (the cameras' calibration)"
            : "give a recording folder or --rig, not both (a recording has its own rig)");
  std::optional<sim::RecordingInfo> info;
  if (!a.recording.empty()) info = sim::readRecordingInfo(a.recording, sim::FrameFiles::Optional);
  const Rig rig = info ? info->rig : loadRig(a.rig);
  if (a.detections.size() < 2)
    throw UsageError("--detections needs the files of at least two cameras");
  if (!a.png.empty() && a.horizons_ms.size() > kPictureHorizons)
    throw UsageError(fmt::format("--png tells at most {} horizons apart by colour, got {}",
                                 kPictureHorizons, a.horizons_ms.size()));
  for (std::size_t i = 0; i < a.horizons_ms.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (a.horizons_ms[i] == a.horizons_ms[j])
        throw UsageError(fmt::format("--horizons-ms: {:g} given twice", a.horizons_ms[i]));
  std::vector<CameraModel> cams;
  std::map<TimeUs, std::vector<track::CameraDetection>> by_time;
  std::string first_id, first_file;  // the first file naming its recording
  long long period_us = 0;
  std::string period_file;
  std::size_t fewest = SIZE_MAX;  // detections in the file with the fewest
  for (const auto& file : a.detections) {
    const DetectionsFile cd = readDetectionsFile(file);
    if (cd.detections.empty())
      std::cerr << fmt::format(
          "track: warning: {} has no detections (camera {}): the track has the other cameras "
          "only\n",
          file, cd.camera);
    for (const auto& c : cams)
      if (c.name == cd.camera) throw Error(file + ": camera " + cd.camera + " given twice");
    try {
      cams.push_back(rig.camera(cd.camera));
    } catch (const Error& e) {
      throw Error(file + ": " + e.what() + " (`rallies detect --camera` sets the name)");
    }
    if (cams.back().kind != CameraKind::Event)
      throw Error(file + ": camera " + cd.camera +
                  " is a frame camera: track takes event cameras' detections (rallies detect)");
    // Files of one recording, of the rig's cameras, on one grid of window ends.
    if (!a.recording.empty()) checkDetectionsOfRecording(cd, file, a.recording);
    if (!cd.recording_id.empty()) {
      if (first_id.empty()) {
        first_id = cd.recording_id;
        first_file = file;
      } else if (cd.recording_id != first_id) {
        throw Error(
            fmt::format("{} and {} are detections of different recordings (recording_id "
                        "{} and {})",
                        first_file, file, first_id, cd.recording_id));
      }
    }
    const CameraModel& cm = cams.back();
    if (cd.width_px > 0 && (cd.width_px != cm.width_px || cd.height_px != cm.height_px))
      throw Error(fmt::format("{}: detections on a {}x{} sensor, but camera {} is {}x{} in the rig",
                              file, cd.width_px, cd.height_px, cm.name, cm.width_px, cm.height_px));
    if (cd.period_us > 0) {
      if (period_us == 0) {
        period_us = cd.period_us;
        period_file = file;
      } else if (cd.period_us != period_us) {
        throw Error(
            fmt::format("{} has a window every {} us, {} every {} us: the cameras' "
                        "detections are grouped by time, so give every camera the same "
                        "rallies detect --period-us",
                        period_file, period_us, file, cd.period_us));
      }
    }
    fewest = std::min(fewest, cd.detections.size());
    // Off the camera's image by more than the ball's radius: a ball cut by the image's border
    // can be answered a little beyond it (pixel centres at 0 .. size - 1), not further.
    std::size_t outside = 0;
    for (const detect::Detection& d : cd.detections) {
      const double m = 0.5 + d.r_px;
      outside += !(d.x_px >= -m && d.x_px <= cm.width_px - 1 + m && d.y_px >= -m &&
                   d.y_px <= cm.height_px - 1 + m);
    }
    if (outside > 0)
      std::cerr << fmt::format(
          "track: warning: {} of the {} detections of {} lie outside camera {}'s {}x{} image "
          "(by more than the ball's radius)\n",
          outside, cd.detections.size(), file, cm.name, cm.width_px, cm.height_px);
    for (const detect::Detection& d : cd.detections) {
      track::CameraDetection m;
      m.camera = cams.size() - 1;
      m.uv_px = Vec2(d.x_px, d.y_px);
      m.velocity_px_per_ms = Vec2(d.vx_px_per_ms, d.vy_px_per_ms);
      m.confidence = d.confidence;
      by_time[d.t_us].push_back(m);
    }
  }
  // The track runs in seconds from the first detection: absolute times (a camera's Unix-epoch
  // microseconds) would lose the steps' microseconds in a double.
  const TimeUs origin_us = by_time.empty() ? 0 : by_time.begin()->first;
  const auto sinceOrigin = [&](TimeUs t) { return double(t - origin_us) * 1e-6; };
  const auto absolute = [&](double t_s) { return double(origin_us) * 1e-6 + t_s; };
  std::vector<track::TimedDetections> steps;
  std::size_t shared = 0;  // steps with detections of two cameras or more
  for (auto& [t, d] : by_time) {
    std::set<std::size_t> seen;
    for (const auto& m : d) seen.insert(m.camera);
    shared += seen.size() >= 2;
    steps.push_back({sinceOrigin(t), std::move(d)});
  }
  // Detections grouped by exact time: files whose windows end at other times (shifted clocks,
  // another grid) meet rarely, and the track is empty without an error.
  if (fewest > 0 && fewest != SIZE_MAX && shared * 2 < fewest)
    std::cerr << fmt::format(
        "track: warning: only {} time steps hold detections of two cameras or more, where the "
        "sparsest file has {}: are the files' times on one grid (the same rallies detect "
        "--period-us, one clock)?\n",
        shared, fewest);
  const physics::Environment env =
      a.physics.empty() ? physics::Environment{} : physics::loadEnvironment(a.physics);
  const auto pts = track::trackDetections(cams, steps, env);

  // Against the truth's table bounces, when the recording has one: the prediction of the last
  // step at least `horizon` before each bounce that updated the filter, after the previous
  // contact (a launched ball's first bounce has none: after the recording's start).
  std::vector<BounceScore> scores;
  const bool has_truth = !a.recording.empty() && fs::exists(fs::path(a.recording) / "truth.h5");
  if (info && !info->truth_file.empty() && !has_truth)
    std::cerr << fmt::format(
        "track: warning: {}'s recording.yaml names its truth {}, which is missing: the bounces "
        "are those the track reached, not scored\n",
        a.recording, info->truth_file);
  if (has_truth && !pts.empty()) {
    const auto contacts = sim::readTruthContacts(a.recording);
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      const auto& c = contacts[k];
      if (c.type != physics::ContactType::Table) continue;
      const double tb = sinceOrigin(c.t_us);
      const double t_prev = k > 0 ? sinceOrigin(contacts[k - 1].t_us) : -1e300;
      // A bounce predicted after the next contact, or 100 ms or more after this bounce, is of a
      // later flight: after a table bounce the ball needs longer than that to come down again.
      const double t_next =
          std::min(k + 1 < contacts.size() ? sinceOrigin(contacts[k + 1].t_us) : 1e300, tb + 0.1);
      if (tb < pts.front().t_s || tb > pts.back().t_s) continue;
      scores.push_back({c.t_us, c.p_m, predictionsBefore(pts, tb, t_prev, t_next, a.horizons_ms)});
    }
  } else {
    scores = predictedBounces(pts, a.horizons_ms, origin_us);
  }
  if (!a.png.empty()) drawTopView(pts, scores, has_truth, a.horizons_ms, a.png);

  std::size_t measured = 0, estimated = 0, without_velocity = 0;
  for (const auto& p : pts) {
    measured += p.measurement.has_value();
    estimated += p.estimate.has_value();
    without_velocity += p.velocity_dropped;
  }
  if (measured == 0)
    std::cerr << "track: warning: no time step has a 3D measurement (one needs detections of two "
                 "cameras at the same time that meet in 3D): there is nothing to track\n";
  if (without_velocity > 0)
    std::cerr << fmt::format(
        "track: warning: at {} of the {} measured steps the cameras' image velocities give a "
        "speed above {:g} m/s, and the step was used without its velocity (are vx_px_per_ms and "
        "vy_px_per_ms in pixels per millisecond?)\n",
        without_velocity, measured, track::AssociationConfig{}.max_speed_mps);
  if (measured > 0 && estimated == 0)
    std::cerr << fmt::format(
        "track: warning: the {} measured steps start no flight (no ball flight fits their "
        "positions and velocities): the track is empty\n",
        measured);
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
      nlohmann::json r{{"t_s", absolute(p.t_s)},
                       {"t_us", origin_us + TimeUs(std::llround(p.t_s * 1e6))},
                       {"segment", p.segment}};
      if (p.measurement) r["measured_p_m"] = v3(p.measurement->p_m);
      if (p.estimate) {
        r["p_m"] = v3(p.estimate->state.p_m);
        r["v_mps"] = v3(p.estimate->state.v_mps);
        r["w_radps"] = v3(p.estimate->state.w_radps);
      }
      if (p.bounce)
        r["next_bounce"] = {{"t_s", absolute(p.bounce->t_s)}, {"p_m", v3(p.bounce->p_m)}};
      j["track"].push_back(r);
    }
    // With truth the true bounces; without, the bounces as their last prediction gives them.
    nlohmann::json bounces = nlohmann::json::array();
    for (const auto& s : scores) {
      nlohmann::json b{{"t_s", double(s.t_us) * 1e-6}, {"p_m", v3(s.p_m)}};
      b["predictions"] = nlohmann::json::array();
      for (std::size_t h = 0; h < s.at.size(); ++h) {
        nlohmann::json ph{{"horizon_ms", a.horizons_ms[h]}};
        if (s.at[h]) {
          ph["predicted_at_s"] = absolute(s.at[h]->t_s);
          ph["t_s"] = absolute(s.at[h]->bounce->t_s);
          ph["p_m"] = v3(s.at[h]->bounce->p_m);
          // Against the true bounce; without a truth, against the last prediction of it.
          const double d_m = (s.at[h]->bounce->p_m - s.p_m).norm();
          const double dt_ms = (s.at[h]->bounce->t_s - sinceOrigin(s.t_us)) * 1e3;
          ph[has_truth ? "error_m" : "from_last_prediction_m"] = d_m;
          ph[has_truth ? "dt_ms" : "dt_from_last_prediction_ms"] = dt_ms;
        }
        b["predictions"].push_back(ph);
      }
      bounces.push_back(b);
    }
    j["true_bounces"] = has_truth ? bounces : nlohmann::json(nullptr);
    j["predicted_bounces"] = has_truth ? nlohmann::json(nullptr) : bounces;
    emitJson(j);
    return;
  }
  std::cout << fmt::format("{} steps, {} with a 3D measurement, {} segments ({} cameras)\n",
                           pts.size(), measured, segments, cams.size());
  // With truth: each true bounce and the error of the predictions made before it. Without: each
  // bounce the track reached, as its last prediction gives it, and where the earlier ones put it.
  std::vector<std::string> header{has_truth ? "true bounce t (s)" : "bounce t (s, last predicted)",
                                  "x, y (m)"};
  for (double h : a.horizons_ms)
    header.push_back(has_truth ? fmt::format("{:g} ms ahead: error, dt", h)
                               : fmt::format("{:g} ms ahead: x, y (m), dt", h));
  Table t(header);
  for (const auto& s : scores) {
    std::vector<std::string> row{fmt::format("{:.3f}", double(s.t_us) * 1e-6),
                                 fmt::format("{:+.3f}, {:+.3f}", s.p_m.x(), s.p_m.y())};
    for (const auto& p : s.at) {
      const double dt_ms = p ? (p->bounce->t_s - sinceOrigin(s.t_us)) * 1e3 : 0.0;
      if (!p)
        row.emplace_back("-");
      else if (has_truth)
        row.push_back(
            fmt::format("{:.1f} cm, {:+.1f} ms", 100 * (p->bounce->p_m - s.p_m).norm(), dt_ms));
      else
        row.push_back(fmt::format("{:+.3f}, {:+.3f}, {:+.1f} ms", p->bounce->p_m.x(),
                                  p->bounce->p_m.y(), dt_ms));
    }
    t.row(row);
  }
  if (!has_truth)
    std::cout << fmt::format("no truth: {} bounces the track reached, as last predicted\n",
                             scores.size());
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
  // The track looks for the next bounce up to 0.5 s ahead (OfflineTrackConfig).
  c->add_option("--horizons-ms", a->horizons_ms,
                "Report the predictions made this long before each bounce (scored with truth; "
                "at most 500 ms, how far ahead the track looks for a bounce)")
      ->check(CLI::Range(0.0, 1e3 * track::OfflineTrackConfig{}.bounce_horizon_s))
      ->capture_default_str();
  c->add_option("--png", a->png,
                "Write a top view of the track and the predicted (and true) bounce points")
      ->check(pngName());
  c->add_flag("--json", a->json, "Print the track and predictions as JSON");
  c->callback([a] { run(*a); });
}

}  // namespace rallies::cli
