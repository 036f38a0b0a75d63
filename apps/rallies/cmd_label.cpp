// rallies label: frame cameras -> 1 kHz event-camera labels, and --check against the truth.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>

#include "commands.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/error.hpp"
#include "rallies/label/check.hpp"
#include "rallies/label/labeller.hpp"

namespace rallies::cli {

namespace {

// Statistics of nothing (n = 0) are null, as "-" in the text.
nlohmann::json toJson(const label::ErrorStats& s) {
  if (s.n == 0) return nullptr;
  return {{"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"max", s.max}, {"n", s.n}};
}

// The spin of each segment as the labelling estimated it (labels.h5's `spin` table).
nlohmann::json spinsJson(const label::LabelResult& res) {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t k = 0; k < res.spins.size(); ++k) {
    const label::SpinEstimate& e = res.spins[k];
    const double rps = e.w_radps.norm() / (2 * kPi);
    const bool has = e.status != label::SpinStatus::TooFew;
    out.push_back({{"segment", k},
                   {"status", label::toString(e.status)},
                   {"orientations", e.orientations},
                   {"used", e.used},
                   {"spin_rps", jsonIf(has, rps)},
                   {"w_radps", has ? nlohmann::json({e.w_radps.x(), e.w_radps.y(), e.w_radps.z()})
                                   : nlohmann::json(nullptr)}});
  }
  return out;
}

std::string spinSummary(const label::LabelResult& res) {
  std::size_t ok = 0, flagged = 0, few = 0;
  for (const auto& e : res.spins) {
    ok += e.status == label::SpinStatus::Ok;
    flagged += e.status == label::SpinStatus::Ambiguous;
    few += e.status == label::SpinStatus::TooFew;
  }
  return fmt::format(
      "  spin: {} segment{}: {} estimated, {} flagged (ambiguous), {} with too few "
      "orientations (labels.h5 `spin`; --json lists them)\n",
      res.spins.size(), res.spins.size() == 1 ? "" : "s", ok, flagged, few);
}

std::string fmtStats(const label::ErrorStats& s, const char* unit, int digits = 2) {
  if (s.n == 0) return "-";
  return fmt::format("{:.{}f} / {:.{}f} / {:.{}f} {} (n {})", s.mean, digits, s.median, digits,
                     s.p95, digits, unit, s.n);
}

nlohmann::json toJson(const label::SpinBin& b) {
  return {{"lo_rps", b.lo_rps},
          {"hi_rps", std::isfinite(b.hi_rps) ? nlohmann::json(b.hi_rps) : nlohmann::json()},
          {"segments", b.segments},
          {"ok", b.ok},
          {"ambiguous", b.ambiguous},
          {"too_few", b.too_few},
          {"wrong", b.wrong},
          {"magnitude_error_pct", toJson(b.magnitude_error_pct)},
          {"magnitude_error_rps", toJson(b.magnitude_error_rps)},
          {"axis_error_deg", toJson(b.axis_error_deg)}};
}

std::string binName(const label::SpinBin& b) {
  if (!std::isfinite(b.hi_rps)) return b.lo_rps > 0 ? fmt::format(">= {:.0f}", b.lo_rps) : "all";
  return fmt::format("{:.0f}-{:.0f}", b.lo_rps, b.hi_rps);
}

std::string spinTable(const std::vector<label::SpinBin>& bins) {
  Table t({"true spin (rps)", "flights", "ok", "flagged", "too few", "wrong",
           "|w| error median (%)", "|w| error median (rps)", "axis error median"});
  for (const auto& b : bins)
    t.row({binName(b), std::to_string(b.segments), std::to_string(b.ok),
           std::to_string(b.ambiguous), std::to_string(b.too_few), std::to_string(b.wrong),
           b.magnitude_error_pct.n ? fmt::format("{:.2f} %", b.magnitude_error_pct.median) : "-",
           b.magnitude_error_rps.n ? fmt::format("{:.2f}", b.magnitude_error_rps.median) : "-",
           b.axis_error_deg.n ? fmt::format("{:.2f} deg", b.axis_error_deg.median) : "-"});
  return t.str();
}

struct Target {
  std::string what;
  std::string ours;
  std::string target;
  std::optional<bool> met;  ///< none: nothing to measure (0 of 0)
};

// A share of `n` of `d` as a percentage, "-" for none of none.
std::string share(std::size_t n, std::size_t d) {
  return d ? fmt::format("{:.2f} %", 100.0 * double(n) / double(d)) : std::string("-");
}

// The label rate as the check's rows name it: "1 kHz" by default.
std::string rateName(TimeUs period_us) {
  return period_us == 1000 ? std::string("1 kHz") : fmt::format("{:g} Hz", 1e6 / double(period_us));
}

std::vector<Target> targets(const label::LabelCheck& c, const std::string& rate) {
  const auto& d = c.detection.back();
  std::vector<Target> t;
  const auto when = [](bool measured, bool ok) {
    return measured ? std::optional<bool>(ok) : std::nullopt;
  };
  t.push_back({"frame detection recall (>= 80 % visible)", share(d.found, d.visible), ">= 99 %",
               when(d.visible > 0, d.recall() >= 0.99)});
  t.push_back({"frame detection precision (candidates)", share(d.true_candidates, d.candidates),
               ">= 99.5 %", when(d.candidates > 0, d.precision() >= 0.995)});
  // A mean over nothing is no measurement: "-", and the target neither met nor missed.
  const auto mean = [](const label::ErrorStats& e, const std::string& text) {
    return e.n ? text : std::string("-");
  };
  t.push_back(
      {"triangulation mean 3D error",
       mean(c.triangulation_error_mm, fmt::format("{:.2f} mm", c.triangulation_error_mm.mean)),
       "<= 3 mm", when(c.triangulation_error_mm.n > 0, c.triangulation_error_mm.mean <= 3.0)});
  t.push_back({"fit residual RMS per axis (all residuals; worst segment axis)",
               mean(c.fit_rms_mm,
                    fmt::format("{:.2f} mm ({:.2f} mm)", c.fit_rms_pooled_mm, c.fit_rms_mm.max)),
               "< 1 mm", when(c.fit_rms_mm.n > 0, c.fit_rms_pooled_mm < 1.0)});
  t.push_back({rate + " position mean error",
               mean(c.position_error_mm, fmt::format("{:.2f} mm", c.position_error_mm.mean)),
               "<= 2 mm", when(c.position_error_mm.n > 0, c.position_error_mm.mean <= 2.0)});
  t.push_back({rate + " velocity mean error",
               mean(c.velocity_error_mps, fmt::format("{:.3f} m/s", c.velocity_error_mps.mean)),
               "<= 0.1 m/s", when(c.velocity_error_mps.n > 0, c.velocity_error_mps.mean <= 0.1)});
  double ce = 0, re = 0, ae = 0;
  std::size_t n = 0, na = 0;
  for (const auto& e : c.event_cameras) {
    ce += e.centre_error_px.mean * double(e.centre_error_px.n);
    re += e.radius_error_px.mean * double(e.radius_error_px.n);
    n += e.centre_error_px.n;
    ae += e.velocity_angle_deg.mean * double(e.velocity_angle_deg.n);
    na += e.velocity_angle_deg.n;
  }
  // Every row, "-" where nothing was measured: the table keeps its shape.
  const auto pooled = [&](const char* what, double sum, std::size_t count, const char* unit,
                          int digits, double limit, const char* wanted) {
    const double v = count ? sum / double(count) : 0.0;
    t.push_back({what, count ? fmt::format("{:.{}f} {}", v, digits, unit) : std::string("-"),
                 wanted, when(count > 0, v <= limit)});
  };
  pooled("event-camera centre mean error", ce, n, "px", 3, 0.3, "<= 0.3 px");
  pooled("event-camera radius mean error", re, n, "px", 3, 0.3, "<= 0.3 px");
  pooled("event-camera velocity angle mean error", ae, na, "deg", 2, 3.0, "<= 3 deg");
  const auto& m = c.contacts;
  const double found = m.reference ? double(m.found) / m.reference : 1.0;
  const double false_share = m.estimated ? double(m.false_found) / m.estimated : 0.0;
  t.push_back({"automatic contacts found within 5 ms",
               m.reference ? fmt::format("{:.1f} % ({}/{})", 100 * found, m.found, m.reference)
                           : std::string("- (0/0)"),
               ">= 95 %", when(m.reference > 0, found >= 0.95)});
  t.push_back({"automatic contacts false",
               m.estimated
                   ? fmt::format("{:.1f} % ({}/{})", 100 * false_share, m.false_found, m.estimated)
                   : std::string("- (0/0)"),
               "<= 2 %", when(m.estimated > 0, false_share <= 0.02)});
  const auto bins = label::summariseSpin(c.spin);
  const auto& b90 = bins[5];
  if (b90.magnitude_error_pct.n) {
    t.push_back(
        {"spin |w| median error (<= 90 rps)",
         fmt::format("{:.2f} % (n {})", b90.magnitude_error_pct.median, b90.magnitude_error_pct.n),
         "<= 10 %", b90.magnitude_error_pct.median <= 10});
    t.push_back({"spin axis median error (<= 90 rps)",
                 fmt::format("{:.2f} deg (n {})", b90.axis_error_deg.median, b90.axis_error_deg.n),
                 "<= 10 deg", b90.axis_error_deg.median <= 10});
  }
  return t;
}

}  // namespace

void addLabelCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto cfg_file = std::make_shared<std::string>();
  auto check = std::make_shared<bool>(false);
  auto json = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  auto md = std::make_shared<bool>(false);
  auto errors = std::make_shared<bool>(false);
  auto contacts = std::make_shared<std::string>();
  auto* c = app.add_subcommand(
      "label",
      "Label a recording from its frame cameras: 3D trajectory and 1 kHz event-camera labels");
  c->add_option("REC", *dir,
                "A recording folder (simulated with --frames) or a folder of them (searched "
                "through its subfolders). Every recording is checked before any is labelled; "
                "one that fails while it is labelled is named, the others are labelled, and the "
                "command exits 1. An earlier REC/labels/labels.h5 is replaced.")
      ->required();
  c->add_option("--config", *cfg_file,
                "Label configuration YAML (default: built-in, see "
                "configs/label.yaml)");
  c->add_option("--contacts", *contacts,
                "Segment at the recording's contacts (truth.h5 of a simulated recording; "
                "refused for a recording without them) or at automatic ones (default: the "
                "config's `contacts`, recording; automatic where a recording has none)")
      ->check(CLI::IsMember({"recording", "auto"}));
  c->add_flag("--check", *check, "Compare every stage with the recording's truth");
  c->add_flag("--json", *json, "Print the summary (and the check) as JSON (no progress bar)");
  c->add_flag("--errors", *errors,
              "With --check: list every missed ball and false candidate of the frame cameras");
  c->add_flag("--md", *md,
              "With --check: print the targets as a markdown table (docs/results.md; no progress "
              "bar)");
  c->add_flag("--quiet", *quiet, "No progress bar");
  c->callback([=] {
    if ((*md || *errors) && !*check)
      throw UsageError(std::string(*md ? "--md" : "--errors") +
                       " is for --check (the labelling alone prints its summary)");
    if (*md && *errors)
      throw UsageError("--errors lists them in the text or the --json output, not with --md");
    label::LabelConfig cfg =
        cfg_file->empty() ? label::LabelConfig{} : label::loadLabelConfig(*cfg_file);
    if (*contacts == "auto") cfg.contacts = label::ContactSource::Auto;
    if (*contacts == "recording") cfg.contacts = label::ContactSource::Recording;
    nlohmann::json all = nlohmann::json::array();
    std::vector<label::SpinSegmentCheck> all_spin;
    std::size_t recordings = 0;
    const auto recs = sim::findRecordings(*dir);
    namespace fs = std::filesystem;
    // A recording's name in the output: its folder's, or its path below REC where REC holds
    // several (recordings in nested folders may share a folder name).
    fs::path top = fs::path(*dir).lexically_normal();
    if (top.filename().empty() && top.has_parent_path()) top = top.parent_path();
    const auto nameOf = [&](const fs::path& rec_dir) {
      const fs::path rel = rec_dir.lexically_relative(top);
      return recs.size() == 1 || rel.empty() || *rel.begin() == ".." ? rec_dir.filename().string()
                                                                     : rel.string();
    };
    // Everything that can be known before the work is checked for every recording first: its
    // description, where its labels go, the truth --check needs, the contacts --contacts
    // recording asks for.
    std::vector<sim::RecordingInfo> infos;
    for (const auto& rec_dir : recs) {
      infos.push_back(sim::readRecordingInfo(rec_dir));
      prepareOutputFile((rec_dir / "labels" / "labels.h5").string(), "labels");
      if (*check) label::requireCheckTruth(infos.back());
      if (*contacts == "recording" && !label::hasContactList(rec_dir))
        throw Error("--contacts recording: '" + rec_dir.string() +
                    "' has no contact list (truth.h5 `contacts`, written by the simulator; "
                    "an imported recording has none): use --contacts auto");
    }
    std::size_t failed = 0;
    for (const auto& info : infos) {
      const fs::path& rec_dir = info.dir;
      const std::string name = nameOf(rec_dir);
      try {
        Progress bar("label " + name, 1.0, !*quiet && !*json && !*md);
        const auto res = label::labelRecording(info, cfg, [&](double f) { bar.update(f); });
        bar.finish();
        if (cfg.contacts == label::ContactSource::Recording &&
            res.contacts_used != label::ContactSource::Recording)
          std::cerr << (label::hasContactList(rec_dir)
                            ? fmt::format("label: note: {} lists no contacts in its span: the "
                                          "segments come from automatic contacts\n",
                                          name)
                            : fmt::format("label: note: {} has no contact list (truth.h5 "
                                          "`contacts`, written by the simulator): the segments "
                                          "come from automatic contacts\n",
                                          name));
        const bool replaced = fs::exists(rec_dir / "labels" / "labels.h5");
        const auto file = label::writeLabels(rec_dir, res, info.rig);
        const double recorded_s = double(info.end_us - info.start_us) * 1e-6;
        nlohmann::json j{
            {"recording", rec_dir.string()},
            {"labels", file.string()},
            {"replaced", replaced},
            {"frame_cameras", res.frame_cameras.size()},
            {"frames", res.frames},
            {"full_frames", res.full_frames},
            {"detections", res.detections.size()},
            {"points", res.points.size()},
            {"segments", res.segments.size()},
            {"contacts_used",
             res.contacts_used == label::ContactSource::Recording ? "recording" : "auto"},
            {"auto_contacts", res.auto_contacts.size()},
            {"label_samples", res.trajectory.size()},
            {"recorded_s", recorded_s},
            {"wall_s", res.timings.total_s},
            {"wall_s_per_recorded_s", recorded_s > 0 ? res.timings.total_s / recorded_s : 0},
            {"timings_s",
             {{"read", res.timings.read_s},
              {"detect", res.timings.detect_s},
              {"triangulate", res.timings.triangulate_s},
              {"fit_and_project", res.timings.fit_s},
              {"spin", res.timings.spin_s}}},
            {"spins", spinsJson(res)}};
        if (!*json && !*md) {
          std::cout << fmt::format(
              "{}: {} frames ({} searched whole) from {} cameras, {} detections, {} 3D points, {} "
              "segment{} ({} contacts), {} label samples -> {}{}\n"
              "  {:.1f} s for {:.2f} recorded s ({:.1f} s per s: read {:.1f}, detect {:.1f}, "
              "triangulate {:.2f}, fit {:.2f}, spin {:.2f})\n",
              name, res.frames, res.full_frames, res.frame_cameras.size(), res.detections.size(),
              res.points.size(), res.segments.size(), res.segments.size() == 1 ? "" : "s",
              res.contacts_used == label::ContactSource::Recording ? "recording's" : "automatic",
              res.trajectory.size(), file.string(), replaced ? " (replaced)" : "",
              res.timings.total_s, recorded_s,
              recorded_s > 0 ? res.timings.total_s / recorded_s : 0.0, res.timings.read_s,
              res.timings.detect_s, res.timings.triangulate_s, res.timings.fit_s,
              res.timings.spin_s);
          if (cfg.spin.enabled) std::cout << spinSummary(res);
        }
        if (*check) {
          const auto ck = label::checkLabels(info, res);
          nlohmann::json cj;
          for (const auto& d : ck.detection) {
            cj["detection"].push_back(
                {{"camera", d.camera.empty() ? "all" : d.camera},
                 {"visible", d.visible},
                 {"found", d.found},
                 {"recall", jsonIf(d.visible > 0, d.recall())},
                 {"candidates", d.candidates},
                 {"precision", jsonIf(d.candidates > 0, d.precision())},
                 {"used", d.used},
                 {"used_precision", jsonIf(d.used > 0, d.usedPrecision())},
                 {"centre_error_px", toJson(d.centre_error_px)},
                 {"mean_offset_px",
                  d.centre_error_px.n ? nlohmann::json({d.mean_offset_px.x(), d.mean_offset_px.y()})
                                      : nlohmann::json(nullptr)}});
          }
          cj["detection_tolerance"] = "max(2 px, the true radius) from the true centre";
          if (*errors) {
            for (const auto& e : ck.detection_errors)
              cj["detection_errors"].push_back(
                  {{"camera", e.camera},
                   {"trigger_us", e.trigger_us},
                   {"kind", e.kind == label::DetectionError::Kind::Miss ? "miss" : "false"},
                   {"candidate_px", {e.candidate_px.x(), e.candidate_px.y()}},
                   {"candidate_radius_px", e.candidate_radius_px},
                   {"truth_px", {e.truth_px.x(), e.truth_px.y()}},
                   {"truth_radius_px", e.truth_radius_px},
                   {"truth_occluded", e.truth_occluded},
                   {"used", e.used}});
          }
          cj["triangulation_error_mm"] = toJson(ck.triangulation_error_mm);
          cj["triangulation_mean_offset_mm"] =
              ck.triangulation_error_mm.n ? nlohmann::json({ck.triangulation_mean_offset_mm.x(),
                                                            ck.triangulation_mean_offset_mm.y(),
                                                            ck.triangulation_mean_offset_mm.z()})
                                          : nlohmann::json(nullptr);
          cj["triangulation_error_near_contact_mm"] =
              toJson(ck.triangulation_error_near_contact_mm);
          cj["fit_rms_mm"] = toJson(ck.fit_rms_mm);
          cj["fit_rms_pooled_mm"] = jsonIf(ck.fit_rms_mm.n > 0, ck.fit_rms_pooled_mm);
          cj["position_error_mm"] = toJson(ck.position_error_mm);
          cj["velocity_error_mps"] = toJson(ck.velocity_error_mps);
          cj["velocity_error_away_from_contacts_mps"] = toJson(ck.velocity_error_away_mps);
          cj["truth_samples"] = ck.truth_samples;
          cj["labelled_samples"] = ck.labelled_samples;
          cj["contacts"] = {
              {"reference", ck.contacts.reference},
              {"found", ck.contacts.found},
              {"estimated", ck.contacts.estimated},
              {"false", ck.contacts.false_found},
              {"mean_abs_dt_ms", jsonIf(ck.contacts.found > 0, ck.contacts.mean_abs_dt_ms)},
              {"tolerance_ms", ck.contact_tolerance_ms}};
          for (const auto& e : ck.event_cameras) {
            cj["event_cameras"].push_back(
                {{"camera", e.camera},
                 {"labels", e.labels},
                 {"centre_error_px", toJson(e.centre_error_px)},
                 {"mean_offset_px",
                  e.centre_error_px.n ? nlohmann::json({e.mean_offset_px.x(), e.mean_offset_px.y()})
                                      : nlohmann::json(nullptr)},
                 {"radius_error_px", toJson(e.radius_error_px)},
                 {"velocity_angle_deg", toJson(e.velocity_angle_deg)},
                 {"velocity_error_px_per_ms", toJson(e.velocity_error_px_per_ms)},
                 {"visibility_agreement", jsonIf(e.labels > 0, e.visibility_agreement)}});
          }
          {
            nlohmann::json sj;
            sj["segments_fitted"] = ck.segments;
            sj["segments"] = nlohmann::json::array();
            for (const auto& r : ck.spin)
              sj["segments"].push_back(
                  {{"segment", r.segment},
                   {"truth_rps", r.truth_rps},
                   {"status", label::toString(r.status)},
                   {"orientations", r.orientations},
                   {"magnitude_error_rps", r.magnitude_error_rps},
                   {"magnitude_error_pct", std::isfinite(r.magnitude_error_pct)
                                               ? nlohmann::json(r.magnitude_error_pct)
                                               : nlohmann::json()},
                   {"axis_error_deg", std::isfinite(r.axis_error_deg)
                                          ? nlohmann::json(r.axis_error_deg)
                                          : nlohmann::json()},
                   {"wrong", r.wrong()}});
            for (const auto& b : label::summariseSpin(ck.spin)) sj["bins"].push_back(toJson(b));
            cj["spin"] = sj;
            all_spin.insert(all_spin.end(), ck.spin.begin(), ck.spin.end());
          }
          const std::string rate = rateName(cfg.label_period_us);
          const auto ts = targets(ck, rate);
          for (const auto& t : ts)
            cj["targets"].push_back(
                {{"what", t.what},
                 {"ours", t.ours},
                 {"target", t.target},
                 {"met", t.met ? nlohmann::json(*t.met) : nlohmann::json(nullptr)}});
          j["check"] = cj;
          if (*md) {
            std::cout << fmt::format("\n**{}** ({} frame cameras, {:.2f} s, {} contacts)\n\n", name,
                                     res.frame_cameras.size(), recorded_s,
                                     res.contacts_used == label::ContactSource::Recording
                                         ? "the recording's"
                                         : "automatic")
                      << "| stage | ours | target | met |\n|---|---|---|---|\n";
            for (const auto& t : ts)
              std::cout << fmt::format("| {} | {} | {} | {} |\n", t.what, t.ours, t.target,
                                       !t.met   ? "-"
                                       : *t.met ? "yes"
                                                : "**no**");
            std::cout << fmt::format("| labelling speed | {:.1f} s per recorded s | - | - |\n",
                                     recorded_s > 0 ? res.timings.total_s / recorded_s : 0.0);
          }
          if (!*json && !*md) {
            Table tab({"camera", "visible", "recall", "candidates", "precision", "used precision",
                       "centre error mean/median/p95", "mean offset x, y"});
            for (const auto& d : ck.detection)
              tab.row(
                  {d.camera.empty() ? "all" : d.camera, std::to_string(d.visible),
                   share(d.found, d.visible), std::to_string(d.candidates),
                   share(d.true_candidates, d.candidates), share(d.true_used, d.used),
                   fmtStats(d.centre_error_px, "px"),
                   fmt::format("{:+.3f}, {:+.3f} px", d.mean_offset_px.x(), d.mean_offset_px.y())});
            std::cout << "\nframe-camera detection (tolerance max(2 px, r))\n" << tab.str();
            std::cout << "\ntriangulation error  " << fmtStats(ck.triangulation_error_mm, "mm")
                      << "   within 5 ms of a contact "
                      << fmtStats(ck.triangulation_error_near_contact_mm, "mm")
                      << fmt::format(
                             "\n  mean offset        {:+.2f}, {:+.2f}, {:+.2f} mm (x, y, z)",
                             ck.triangulation_mean_offset_mm.x(),
                             ck.triangulation_mean_offset_mm.y(),
                             ck.triangulation_mean_offset_mm.z())
                      << "\nfit residual RMS     " << fmtStats(ck.fit_rms_mm, "mm")
                      << "   (of each segment's axes; the targets' figure pools the residuals)"
                      << fmt::format("\n{:<21}", rate + " position error")
                      << fmtStats(ck.position_error_mm, "mm")
                      << fmt::format("\n{:<21}", rate + " velocity error")
                      << fmtStats(ck.velocity_error_mps, "m/s", 3) << "   away from contacts "
                      << fmtStats(ck.velocity_error_away_mps, "m/s", 3)
                      << fmt::format(
                             "\ncovered              {} of {} truth samples (a label every {} us; "
                             "those at a truth sample's time are compared)\n",
                             ck.labelled_samples, ck.truth_samples, cfg.label_period_us);
            Table et({"event camera", "labels", "centre error", "mean offset x, y", "radius error",
                      "velocity angle", "visibility agreement"});
            for (const auto& e : ck.event_cameras)
              et.row(
                  {e.camera, std::to_string(e.labels), fmtStats(e.centre_error_px, "px", 3),
                   fmt::format("{:+.3f}, {:+.3f} px", e.mean_offset_px.x(), e.mean_offset_px.y()),
                   fmtStats(e.radius_error_px, "px", 3), fmtStats(e.velocity_angle_deg, "deg"),
                   fmt::format("{:.1f} %", 100 * e.visibility_agreement)});
            std::cout << "\n" << et.str();
            if (cfg.spin.enabled)
              std::cout << fmt::format(
                               "\nspin: {} of {} flights seen by the spin cameras (at least one "
                               "identified orientation)\n",
                               ck.spin.size(), ck.segments)
                        << spinTable(label::summariseSpin(ck.spin));
            else
              std::cout << "\nspin: not estimated (the label config's spin: enabled: false)\n";
            Table tt({"target", "ours", "wanted", "met"});
            for (const auto& t : ts)
              tt.row({t.what, t.ours, t.target, !t.met ? "-" : *t.met ? "yes" : "NO"});
            std::cout << "\n" << tt.str();
            if (*errors) {
              Table er({"camera", "trigger (us)", "kind", "candidate (px)", "truth (px)",
                        "truth r (px)", "occluded"});
              for (const auto& e : ck.detection_errors)
                er.row({e.camera, std::to_string(e.trigger_us),
                        e.kind == label::DetectionError::Kind::Miss
                            ? "miss"
                            : (e.used ? "false, used" : "false"),
                        e.kind == label::DetectionError::Kind::Miss
                            ? "-"
                            : fmt::format("{:.1f}, {:.1f}", e.candidate_px.x(), e.candidate_px.y()),
                        fmt::format("{:.1f}, {:.1f}", e.truth_px.x(), e.truth_px.y()),
                        fmt::format("{:.1f}", e.truth_radius_px),
                        fmt::format("{:.2f}", e.truth_occluded)});
              std::cout << "\n" << er.str();
            }
          }
        }
        all.push_back(j);
        ++recordings;
      } catch (const Error& e) {
        // One recording: its error is the command's. Several: named, and the others go on.
        if (infos.size() == 1) throw;
        ++failed;
        std::cerr << "error: " << name << ": " << e.what() << "\n";
        all.push_back({{"recording", rec_dir.string()}, {"error", e.what()}});
      }
    }
    if (*check && cfg.spin.enabled && recordings > 1 && !*json) {
      const auto bins = label::summariseSpin(all_spin);
      if (*md) {
        std::cout << fmt::format("\n**spin, all {} recordings** ({} flights seen)\n\n", recordings,
                                 all_spin.size())
                  << "| true spin (rps) | flights | ok | flagged | too few | wrong | \\|w\\| error "
                     "median (%) | \\|w\\| error median (rps) | axis error median |\n"
                     "|---|---|---|---|---|---|---|---|---|\n";
        for (const auto& b : bins)
          std::cout << fmt::format(
              "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", binName(b), b.segments, b.ok,
              b.ambiguous, b.too_few, b.wrong,
              b.magnitude_error_pct.n ? fmt::format("{:.2f} %", b.magnitude_error_pct.median) : "-",
              b.magnitude_error_rps.n ? fmt::format("{:.2f}", b.magnitude_error_rps.median) : "-",
              b.axis_error_deg.n ? fmt::format("{:.2f} deg", b.axis_error_deg.median) : "-");
      } else {
        std::cout << fmt::format("\nspin, all {} recordings ({} flights seen)\n", recordings,
                                 all_spin.size())
                  << spinTable(bins);
      }
    }
    if (*json) emitJson(infos.size() == 1 ? all[0] : all);
    if (failed > 0)
      throw Error(
          fmt::format("{} of the {} recordings could not be labelled (named above); the "
                      "other {} were",
                      failed, infos.size(), infos.size() - failed));
  });
}

}  // namespace rallies::cli
