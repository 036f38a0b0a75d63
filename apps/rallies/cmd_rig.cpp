// `rallies rig show`: a rig's cameras, how well they cover the play volume, and a top view.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/core/table.hpp"
#include "rallies/viz/rig_view.hpp"

namespace rallies::cli {
namespace {

struct ShowOptions {
  std::string file;
  bool json = false;
  std::string png;
  double step_m = 0.1;
  double margin_px = 10.0;
};

/// The ball position at which `rig show` reports apparent radii: the centre of the table surface.
const Vec3 kTableCentre = Vec3::Zero();
/// Event cameras should see the air over the table up to this height.
constexpr double kOverTableTopM = 1.0;

struct CountStats {
  int min = 0;
  int max = 0;
  double mean = 0;
  double share_at_least_2 = 0;
  double share_at_least_3 = 0;
};

struct Summary {
  CountStats event;
  CountStats frame;
  std::size_t over_table_points = 0;
  int over_table_min_event = 0;
  double over_table_share_event_at_least_2 = 0;
};

CountStats stats(const Coverage& cov, bool event) {
  CountStats s;
  s.min = 1 << 30;
  long sum = 0;
  std::size_t n2 = 0;
  std::size_t n3 = 0;
  for (const auto& p : cov.points) {
    const int n = event ? p.event_cameras : p.frame_cameras;
    s.min = std::min(s.min, n);
    s.max = std::max(s.max, n);
    sum += n;
    n2 += n >= 2;
    n3 += n >= 3;
  }
  const double count = double(std::max<std::size_t>(cov.points.size(), 1));
  s.mean = double(sum) / count;
  s.share_at_least_2 = double(n2) / count;
  s.share_at_least_3 = double(n3) / count;
  if (cov.points.empty()) s.min = 0;
  return s;
}

// The share of the grid's points each camera sees (in its image, inside the margin), in the
// rig's order (computeCoverage refuses an empty grid).
std::vector<double> seenShares(const Rig& rig, const Coverage& cov, double margin_px) {
  std::vector<double> out;
  for (const auto& c : rig.cameras) {
    std::size_t n = 0;
    for (const auto& p : cov.points) n += sees(c, p.p_m, margin_px);
    out.push_back(double(n) / double(std::max<std::size_t>(cov.points.size(), 1)));
  }
  return out;
}

Summary summarise(const Coverage& cov) {
  Summary s;
  s.event = stats(cov, true);
  s.frame = stats(cov, false);
  const TableGeometry table;
  s.over_table_min_event = 1 << 30;
  std::size_t n2 = 0;
  for (const auto& p : cov.points) {
    if (!table.over(p.p_m.x(), p.p_m.y()) || p.p_m.z() < table.surface_z_m ||
        p.p_m.z() > table.surface_z_m + kOverTableTopM) {
      continue;
    }
    ++s.over_table_points;
    s.over_table_min_event = std::min(s.over_table_min_event, p.event_cameras);
    n2 += p.event_cameras >= 2;
  }
  if (s.over_table_points == 0) {
    s.over_table_min_event = 0;
  } else {
    s.over_table_share_event_at_least_2 = double(n2) / double(s.over_table_points);
  }
  return s;
}

/// Rounds away the binary noise of grid coordinates (0.30000000000000004 -> 0.3).
double tidy(double v) {
  return std::round(v * 1e6) / 1e6;
}

nlohmann::json vecJson(const Vec3& v) {
  return {tidy(v.x()), tidy(v.y()), tidy(v.z())};
}

std::string vecText(const Vec3& v) {
  return fmt::format("({:+.2f}, {:+.2f}, {:+.2f})", v.x(), v.y(), v.z());
}

// Rounded down, so that 100.0% means every point (99.95% reads 99.9%).
std::string percent(double share) {
  return fmt::format("{:.1f}%", std::floor(1000.0 * share) / 10.0);
}

nlohmann::json toJson(const ShowOptions& opt, const Rig& rig, const Coverage& cov, const Summary& s,
                      const std::vector<double>& seen) {
  nlohmann::json cams = nlohmann::json::array();
  for (std::size_t k = 0; k < rig.cameras.size(); ++k) {
    const CameraModel& c = rig.cameras[k];
    nlohmann::json j = {
        {"name", c.name},
        {"kind", toString(c.kind)},
        {"resolution", {c.width_px, c.height_px}},
        {"intrinsics", {c.fx_px, c.fy_px, c.cx_px, c.cy_px}},
        {"distortion", {c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2}},
        {"position", vecJson(c.world_from_camera.t)},
        {"direction", vecJson(c.world_from_camera.R.col(2))},
        {"ball_radius_px_at_table_centre", apparentRadius(c, kTableCentre, kBallRadiusM)},
        {"sees_table_centre", sees(c, kTableCentre, opt.margin_px)},
        {"share_of_play_volume_seen", seen[k]},
    };
    if (c.kind == CameraKind::Frame) {
      j["frame_rate_hz"] = c.frame_rate_hz;
      j["exposure_us"] = c.exposure_us;
      j["bayer"] = c.bayer_pattern;
    }
    cams.push_back(std::move(j));
  }
  const auto countJson = [](const CountStats& c) {
    return nlohmann::json{{"min", c.min},
                          {"max", c.max},
                          {"mean", c.mean},
                          {"share_at_least_2", c.share_at_least_2},
                          {"share_at_least_3", c.share_at_least_3}};
  };
  nlohmann::json points = nlohmann::json::array();
  for (const auto& p : cov.points) {
    points.push_back(
        {tidy(p.p_m.x()), tidy(p.p_m.y()), tidy(p.p_m.z()), p.event_cameras, p.frame_cameras});
  }
  return {
      {"rig", {{"name", rig.name}, {"description", rig.description}, {"file", opt.file}}},
      {"play_volume",
       {{"min", vecJson(rig.volume.min_m)},
        {"max", vecJson(rig.volume.max_m)},
        {"exclude_under_table", rig.volume.exclude_under_table}}},
      {"cameras", std::move(cams)},
      {"coverage",
       {{"step_m", cov.step_m},
        {"spacing_m", vecJson(cov.spacing_m)},
        {"grid_size", {cov.size.x(), cov.size.y(), cov.size.z()}},
        {"margin_px", opt.margin_px},
        {"grid_points", cov.points.size()},
        {"event_cameras", countJson(s.event)},
        {"frame_cameras", countJson(s.frame)},
        {"min_event", cov.min_event},
        {"min_frame", cov.min_frame},
        {"share_frame_at_least_3", cov.share_frame_at_least_3},
        {"share_event_at_least_2", cov.share_event_at_least_2},
        {"over_table",
         {{"z_max_m", kOverTableTopM},
          {"grid_points", s.over_table_points},
          // Statistics over no point are null.
          {"min_event", jsonIf(s.over_table_points > 0, s.over_table_min_event)},
          {"share_event_at_least_2",
           jsonIf(s.over_table_points > 0, s.over_table_share_event_at_least_2)}}},
        {"point_fields", {"x_m", "y_m", "z_m", "n_event", "n_frame"}},
        {"points", std::move(points)}}},
  };
}

std::string toText(const ShowOptions& opt, const Rig& rig, const Coverage& cov, const Summary& s,
                   const std::vector<double>& seen) {
  std::string out =
      fmt::format("rig '{}'{}\n", rig.name, rig.description.empty() ? "" : ": " + rig.description);
  out +=
      fmt::format("{} cameras: {} event, {} frame\n\n", rig.cameras.size(),
                  rig.indicesOf(CameraKind::Event).size(), rig.indicesOf(CameraKind::Frame).size());
  Table cams({"name", "kind", "resolution", "fx (px)", "position (m)", "viewing direction",
              "ball radius at table centre [px]", "play volume seen"});
  for (std::size_t k = 0; k < rig.cameras.size(); ++k) {
    const CameraModel& c = rig.cameras[k];
    const double r = apparentRadius(c, kTableCentre, kBallRadiusM);
    cams.row(
        {c.name, toString(c.kind), fmt::format("{}x{}", c.width_px, c.height_px),
         fmt::format("{:.1f}", c.fx_px), vecText(c.world_from_camera.t),
         vecText(c.world_from_camera.R.col(2)),
         fmt::format("{:.2f}{}", r, sees(c, kTableCentre, opt.margin_px) ? "" : " (not in view)"),
         percent(seen[k])});
  }
  out += cams.str();
  const Vec3& lo = rig.volume.min_m;
  const Vec3& hi = rig.volume.max_m;
  out += fmt::format(
      "\ncoverage of the play volume x [{:.2f}, {:.2f}], y [{:.2f}, {:.2f}], z [{:.2f}, {:.2f}] m"
      "{}:\n{} grid points ({} x {} x {}, spacing {:.3f}, {:.3f}, {:.3f} m), image margin {} "
      "px\n\n",
      lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z(),
      rig.volume.exclude_under_table ? ", under the table excluded" : "", cov.points.size(),
      cov.size.x(), cov.size.y(), cov.size.z(), cov.spacing_m.x(), cov.spacing_m.y(),
      cov.spacing_m.z(), opt.margin_px);
  Table counts({"cameras per point", "min", "mean", "max", ">= 2", ">= 3"});
  for (const auto& [label, c] : {std::pair{"event", s.event}, std::pair{"frame", s.frame}}) {
    counts.row({label, std::to_string(c.min), fmt::format("{:.2f}", c.mean), std::to_string(c.max),
                percent(c.share_at_least_2), percent(c.share_at_least_3)});
  }
  out += counts.str();
  out +=
      fmt::format("\npoints seen by >= 3 frame cameras: {}\n", percent(cov.share_frame_at_least_3));
  out +=
      fmt::format("points seen by >= 2 event cameras: {}\n", percent(cov.share_event_at_least_2));
  out += s.over_table_points == 0
             ? fmt::format("over the table (z in [0, {:.1f}] m): no grid points\n", kOverTableTopM)
             : fmt::format(
                   "over the table (z in [0, {:.1f}] m, {} points): min {} event "
                   "cameras, {} seen by >= 2\n",
                   kOverTableTopM, s.over_table_points, s.over_table_min_event,
                   percent(s.over_table_share_event_at_least_2));
  return out;
}

void runShow(const ShowOptions& opt) {
  prepareOutputFile(opt.png, "--png");
  if (!(opt.step_m > 0.0) || !std::isfinite(opt.step_m)) {
    throw UsageError(fmt::format("--step must be a positive number of metres, got {}", opt.step_m));
  }
  if (!(opt.margin_px >= 0.0) || !std::isfinite(opt.margin_px)) {
    throw UsageError(
        fmt::format("--margin must be a non-negative number of pixels, got {}", opt.margin_px));
  }
  const Rig rig = loadRig(opt.file);
  const Coverage cov = computeCoverage(rig, opt.step_m, opt.margin_px);
  const Summary s = summarise(cov);
  const std::vector<double> seen = seenShares(rig, cov, opt.margin_px);
  // On stderr, with text or JSON alike.
  for (std::size_t k = 0; k < rig.cameras.size(); ++k)
    if (seen[k] == 0.0)
      std::cerr << fmt::format(
          "warning: {} sees none of the grid's points of the play volume (check its pose; a "
          "camera with a narrow view may need a smaller --step)\n",
          rig.cameras[k].name);
  if (!opt.png.empty()) viz::drawRigTopView(rig, cov).savePng(opt.png);
  if (opt.json) {
    emitJson(toJson(opt, rig, cov, s, seen));
  } else {
    std::string text = toText(opt, rig, cov, s, seen);
    if (!opt.png.empty()) text += "top view written to " + opt.png + "\n";
    std::fwrite(text.data(), 1, text.size(), stdout);
  }
}

}  // namespace

void addRigCommand(CLI::App& app) {
  CLI::App* rig = app.add_subcommand("rig", "Camera rigs");
  rig->require_subcommand(1);
  CLI::App* show = rig->add_subcommand(
      "show", "Print a rig's cameras and how many of them see each point of its play volume");
  auto opt = std::make_shared<ShowOptions>();
  show->add_option("RIG", opt->file, "rig file (YAML, e.g. configs/lab_a.yaml)")->required();
  show->add_flag("--json", opt->json, "print the report, with every grid point, as JSON");
  show->add_option("--png", opt->png, "also draw the rig seen from above into this PNG file")
      ->check(pngName());
  show->add_option("--step", opt->step_m, "coverage grid step in metres")->capture_default_str();
  show->add_option("--margin", opt->margin_px,
                   "a point counts as seen when it projects this many pixels inside the image")
      ->capture_default_str();
  show->callback([opt] { runShow(*opt); });
}

}  // namespace rallies::cli
