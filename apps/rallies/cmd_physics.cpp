// rallies physics fit: calibrates the flight and table constants on measured flights.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/flights.hpp"
#include "rallies/physics/calibration.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::cli {
namespace {

using physics::CalibrationResult;
using physics::ConventionResult;
using physics::GlobalConstants;

struct FitArgs {
  std::string trajectories;
  std::string physics_file;
  std::string png;
  std::string out_config;
  std::string json_file;
  std::vector<std::string> conventions;
  bool json = false;
  bool quiet = false;
  bool diagnose_spin = false;
  bool fit_spin_rotation = false;
  bool fit_spin_yaw = false;
  bool fit_time_scale = false;
  double spin_prior = 1000.0;
  double fit_spin_prior = 100.0;
  double along_spin_prior = 10.0;
  bool fixed_spins = false;
  int cross_validate = 0;
  bool no_tilt = false;
  bool no_spin_scale = false;
  int threads = 1;
  int max_flights = 0;
  int max_iterations = 100;
};

nlohmann::json constantsJson(const GlobalConstants& g) {
  return {{"k_drag_per_m", g.k_drag_per_m},
          {"k_magnus", g.k_magnus},
          {"table_restitution", g.restitution},
          {"table_friction", g.friction},
          {"data_z_offset_m", g.z_offset_m},
          {"spin_rotation_deg", g.spin_rotation.norm() * 180.0 / kPi},
          {"data_time_scale", g.time_scale},
          {"spin_scale", g.spin_scale},
          {"data_tilt_deg", {g.tilt_x_rad * 180.0 / kPi, g.tilt_y_rad * 180.0 / kPi}},
          {"spin_rotation_axis_angle_rad",
           {g.spin_rotation.x(), g.spin_rotation.y(), g.spin_rotation.z()}}};
}

nlohmann::json summaryJson(const physics::EvaluationSummary& s) {
  return {{"median_pre_bounce_rms_m", s.median_pre_m},
          {"median_post_bounce_100ms_rms_m", s.median_post_m},
          {"median_post_bounce_100ms_rms_xyz_m",
           {s.median_post_axes_m.x(), s.median_post_axes_m.y(), s.median_post_axes_m.z()}},
          {"median_post_bounce_100ms_rms_without_y_m", s.median_post_without_y_m},
          {"mean_pre_bounce_rms_m", s.mean_pre_m},
          {"mean_post_bounce_100ms_rms_m", s.mean_post_m},
          {"flights", s.flights.size()},
          {"flights_with_bounce", s.flights_with_bounce}};
}

std::string mm(double m) {
  return fmt::format("{:.1f}", 1e3 * m);
}

void writeOverlay(const std::vector<io::MeasuredFlight>& flights, const physics::Environment& base,
                  const ConventionResult& best, const std::string& file) {
  // Up to six flights with a bounce, spread over the set: side view (x along the table, z).
  std::vector<std::size_t> pick;
  std::vector<std::size_t> with_bounce;
  for (std::size_t i = 0; i < best.evaluation.flights.size(); ++i) {
    if (best.evaluation.flights[i].has_bounce && best.evaluation.flights[i].post_samples > 0) {
      with_bounce.push_back(i);
    }
  }
  const std::size_t n_show = std::min<std::size_t>(6, with_bounce.size());
  for (std::size_t k = 0; k < n_show; ++k) {
    pick.push_back(with_bounce[k * with_bounce.size() / std::max<std::size_t>(1, n_show)]);
  }
  const int panel_w = 560, panel_h = 330, cols = 2;
  const int rows = std::max(1, int((pick.size() + 1) / 2));
  viz::Canvas canvas(cols * panel_w, rows * panel_h + 40);
  canvas.text({20, 28},
              fmt::format("Measured (dots: blue before the bounce, green after) vs model (red "
                          "line): pre-bounce fit, then predicted through the bounce. Spin {}.",
                          physics::toString(best.convention)),
              viz::colors::kBlack, 0.55);
  for (std::size_t k = 0; k < pick.size(); ++k) {
    const auto& ev = best.evaluation.flights[pick[k]];
    const io::MeasuredFlight* f = nullptr;
    for (const auto& fl : flights) {
      if (fl.id == ev.id) f = &fl;
    }
    if (!f) continue;
    const auto pred = physics::predictFlight(*f, base, best.constants, ev.initial, ev.t0_s);
    double x0 = 1e9, x1 = -1e9, z0 = 1e9, z1 = -1e9;
    for (const auto& p : f->p_m) {
      x0 = std::min(x0, p.x());
      x1 = std::max(x1, p.x());
      z0 = std::min(z0, p.z());
      z1 = std::max(z1, p.z());
    }
    const int left = int(k % 2) * panel_w + 70;
    const int top = int(k / 2) * panel_h + 40 + 40;
    const auto frame = viz::PlotFrame(left, top, panel_w - 100, panel_h - 100, x0 - 0.05, x1 + 0.05,
                                      z0 - 0.05, z1 + 0.05);
    frame.drawAxes(canvas, "x (m)", "z (m)",
                   fmt::format("flight {}: pre {} mm, post {} mm", ev.id, mm(ev.rms_pre_m),
                               mm(ev.rms_post_m)));
    std::vector<Vec2> line;
    for (const auto& p : pred) line.push_back(frame.toPx(p.x(), p.z()));
    canvas.polyline(line, viz::colors::kRed, 2);
    for (std::size_t j = 0; j < f->p_m.size(); ++j) {
      const bool pre = j < ev.pre_samples;
      canvas.circle(frame.toPx(f->p_m[j].x(), f->p_m[j].z()), 2.5,
                    pre ? viz::colors::kBlue : viz::colors::kGreen, -1);
    }
  }
  canvas.savePng(file);
}

void runFit(const FitArgs& a) {
  if (a.trajectories.empty()) throw UsageError("--trajectories DIR is required");
  if (!a.fixed_spins && (a.fit_spin_rotation || a.fit_spin_yaw)) {
    throw UsageError(
        "--fit-spin-rotation and --fit-spin-yaw need --fixed-spins (a rotation of the "
        "measured spins' frame is only defined when the fit holds them fixed)");
  }
  if (a.cross_validate == 1) throw UsageError("--cross-validate needs at least 2 folds (0 = off)");
  requireDistinct(a.conventions, "--conventions");
  // The fit takes minutes: its outputs' places are checked first.
  prepareOutputFile(a.out_config, "--out-config");
  prepareOutputFile(a.json_file, "--json-file");
  prepareOutputFile(a.png, "--png");
  auto flights = io::readSpinDoeTrajectories(a.trajectories, std::size_t(a.max_flights));
  physics::Environment base =
      a.physics_file.empty() ? physics::Environment{} : physics::loadEnvironment(a.physics_file);
  physics::CalibrationOptions opt;
  opt.threads = a.threads;
  opt.verbose = !a.quiet;
  opt.max_iterations = a.max_iterations;
  opt.fit_spin_rotation = a.fit_spin_rotation;
  opt.fit_spin_yaw = a.fit_spin_yaw;
  opt.fit_time_scale = a.fit_time_scale;
  opt.spin_prior_radps = a.spin_prior;
  opt.fit_flight_spins = !a.fixed_spins;
  opt.fit_spin_prior_radps = a.fit_spin_prior;
  opt.along_spin_prior_radps = a.along_spin_prior;
  opt.fit_tilt = !a.no_tilt;
  opt.fit_spin_scale = !a.no_spin_scale;
  if (!a.conventions.empty()) {
    opt.conventions.clear();
    for (const auto& name : a.conventions) {
      bool found = false;
      for (auto c : {physics::SpinConvention::AsGiven, physics::SpinConvention::Negated,
                     physics::SpinConvention::SwappedXY, physics::SpinConvention::SwappedXYNegated,
                     physics::SpinConvention::Perpendicular, physics::SpinConvention::Ignored}) {
        if (name == physics::toString(c)) {
          opt.conventions.push_back(c);
          found = true;
        }
      }
      if (!found) {
        throw UsageError(
            "unknown spin convention '" + name +
            "' (as-given, negated, swapped-xy, swapped-xy-negated, perpendicular, ignored)");
      }
    }
  }
  if (!a.quiet)
    std::fprintf(stderr, "physics fit: %zu flights from %s\n", flights.size(),
                 a.trajectories.c_str());
  const CalibrationResult res = physics::calibrate(flights, base, opt);
  const ConventionResult& best = res.bestResult();
  if (!std::isfinite(best.evaluation.median_pre_m) || !std::isfinite(best.constants.k_drag_per_m) ||
      !std::isfinite(best.constants.k_magnus) || !std::isfinite(best.constants.restitution) ||
      !std::isfinite(best.constants.friction))
    throw Error("physics fit: the fit on " + a.trajectories +
                " did not converge to finite constants (no config or report written)");
  if (best.evaluation.flights_with_bounce == 0)
    throw Error(fmt::format(
        "physics fit: none of the {} flights of {} has a table bounce with samples after it: the "
        "table's restitution and friction are not determined (no config or report written)",
        flights.size(), a.trajectories));

  if (a.diagnose_spin) {
    const auto d = physics::diagnoseSpin(flights, base, best.constants, opt);
    std::cerr << "spin diagnostic over " << d.ids.size() << " flights: median post-bounce RMS "
              << mm(d.median_post_m) << " mm with freely fitted spins\nA (fitted = A measured):\n"
              << d.map << "\nR:\n"
              << d.rotation << "\ndet R = " << d.rotation.determinant() << "\nS:\n"
              << d.stretch << "\nmedian angle(fitted, R measured) = " << d.median_angle_deg
              << " deg\n";
    for (std::size_t i = 0; i < d.ids.size(); ++i) {
      std::cerr << d.ids[i] << " measured " << d.measured_radps[i].transpose() << "  fitted "
                << d.fitted_radps[i].transpose() << "\n";
    }
  }
  std::optional<physics::CrossValidation> cv;
  if (a.cross_validate > 0) {
    physics::CalibrationOptions cv_opt = opt;
    cv_opt.conventions = {best.convention};
    cv = physics::crossValidate(flights, base, cv_opt, a.cross_validate);
  }
  // The flights the fit used (those with at least 4 samples before their bounce), and the others.
  const std::size_t used = best.evaluation.flights.size();
  std::vector<std::string> left_out;
  for (const auto& f : flights)
    if (std::none_of(best.evaluation.flights.begin(), best.evaluation.flights.end(),
                     [&](const physics::FlightEvaluation& e) { return e.id == f.id; }))
      left_out.push_back(f.id);
  // Six constants and a tilt from a handful of flights: possible, not meaningful.
  if (used < 10)
    std::cerr << fmt::format(
        "warning: the fit used {} flight{}: its constants are poorly determined (the shipped "
        "config comes from 96)\n",
        used, used == 1 ? "" : "s");
  if (best.constants.k_magnus < 0)
    std::cerr << fmt::format(
        "warning: k_magnus = {:.6f} is negative: a Magnus force against the spin's lift, not "
        "physical (too few flights, or a wrong spin convention)\n",
        best.constants.k_magnus);
  if (!a.out_config.empty()) {
    std::ofstream out(a.out_config);
    if (!out) throw Error("cannot write '" + a.out_config + "'");
    out << fmt::format(
        "# Physics constants fitted by `rallies physics fit` on {} measured flight{}\n"
        "# (spin convention: {}). Median pre-bounce RMS {} mm, post-bounce (100 ms) RMS {} mm.\n"
        "flight:\n  k_drag_per_m: {:.5f}\n  k_magnus: {:.6f}\n"
        "table:\n  restitution: {:.4f}\n  friction: {:.4f}\n",
        used, used == 1 ? "" : "s", physics::toString(best.convention),
        mm(best.evaluation.median_pre_m), mm(best.evaluation.median_post_m),
        best.constants.k_drag_per_m, best.constants.k_magnus, best.constants.restitution,
        best.constants.friction);
    if (!out) throw Error("cannot write '" + a.out_config + "'");
  }
  if (!a.png.empty()) writeOverlay(flights, base, best, a.png);

  if (a.json || !a.json_file.empty()) {
    nlohmann::json j;
    j["flights"] = flights.size();
    j["flights_used"] = used;
    j["flights_left_out"] = left_out;  // fewer than 4 samples before the bounce
    j["best_convention"] = physics::toString(best.convention);
    j["constants"] = constantsJson(best.constants);
    j["summary"] = summaryJson(best.evaluation);
    j["textbook"] = {{"constants", constantsJson(physics::textbookConstants())},
                     {"summary", summaryJson(res.textbook)}};
    j["targets"] = {{"median_pre_bounce_rms_m", 0.005}, {"median_post_bounce_100ms_rms_m", 0.020}};
    j["flight_spins_fitted"] = opt.fit_flight_spins;
    j["spin_priors_radps"] = {
        {"fit",
         opt.fit_flight_spins ? nlohmann::json(opt.fit_spin_prior_radps) : nlohmann::json(nullptr)},
        {"evaluation", opt.spin_prior_radps},
        {"along_flight", opt.along_spin_prior_radps}};
    if (cv) {
      nlohmann::json folds = nlohmann::json::array();
      for (std::size_t k = 0; k < cv->fold_constants.size(); ++k) {
        folds.push_back({{"convention", physics::toString(cv->fold_conventions[k])},
                         {"constants", constantsJson(cv->fold_constants[k])}});
      }
      j["cross_validation"] = {{"folds", folds}, {"held_out", summaryJson(cv->held_out)}};
    }
    for (const auto& c : res.candidates) {
      j["conventions"].push_back({{"convention", physics::toString(c.convention)},
                                  {"cost", c.final_cost},
                                  {"iterations", c.iterations},
                                  {"constants", constantsJson(c.constants)},
                                  {"summary", summaryJson(c.evaluation)}});
    }
    for (const auto& f : best.evaluation.flights) {
      j["per_flight"].push_back(
          {{"id", f.id},
           {"samples", f.samples},
           {"pre_samples", f.pre_samples},
           {"post_samples", f.post_samples},
           {"has_bounce", f.has_bounce},
           {"rms_pre_m", f.rms_pre_m},
           {"rms_post_m", f.has_bounce ? nlohmann::json(f.rms_post_m) : nlohmann::json(nullptr)},
           {"rms_post_xyz_m", f.has_bounce
                                  ? nlohmann::json({f.rms_post_axes_m.x(), f.rms_post_axes_m.y(),
                                                    f.rms_post_axes_m.z()})
                                  : nlohmann::json(nullptr)},
           {"mean_post_xyz_m", f.has_bounce
                                   ? nlohmann::json({f.mean_post_axes_m.x(), f.mean_post_axes_m.y(),
                                                     f.mean_post_axes_m.z()})
                                   : nlohmann::json(nullptr)},
           {"initial_velocity_mps",
            {f.initial.v_mps.x(), f.initial.v_mps.y(), f.initial.v_mps.z()}},
           {"initial_spin_radps",
            {f.initial.w_radps.x(), f.initial.w_radps.y(), f.initial.w_radps.z()}}});
    }
    emitJson(j, a.json_file);
    if (a.json) return;
  }
  Table conv({"spin convention", "cost", "k_d (1/m)", "k_m", "e", "mu", "z offset (m)",
              "spin rot (deg)", "time scale", "tilt (deg)", "median pre (mm)",
              "median post 100 ms (mm)"});
  const auto addRow = [&](const std::string& name, const std::string& cost,
                          const GlobalConstants& g, const physics::EvaluationSummary& s) {
    conv.row({name, cost, fmt::format("{:.4f}", g.k_drag_per_m), fmt::format("{:.5f}", g.k_magnus),
              fmt::format("{:.4f}", g.restitution), fmt::format("{:.4f}", g.friction),
              fmt::format("{:.4f}", g.z_offset_m),
              fmt::format("{:.1f}", g.spin_rotation.norm() * 180.0 / kPi),
              fmt::format("{:.4f}", g.time_scale),
              fmt::format("{:.2f},{:.2f}", g.tilt_x_rad * 180 / kPi, g.tilt_y_rad * 180 / kPi),
              mm(s.median_pre_m), mm(s.median_post_m)});
  };
  addRow("textbook (as-given)", "-", physics::textbookConstants(), res.textbook);
  for (const auto& c : res.candidates) {
    addRow(physics::toString(c.convention) + std::string(&c == &best ? " (best)" : ""),
           fmt::format("{:.4g}", c.final_cost), c.constants, c.evaluation);
  }
  std::cout << "Calibration on "
            << (left_out.empty() ? fmt::format("{} flights", used)
                                 : fmt::format("{} of the {} flights read (left out, fewer than 4 "
                                               "samples before the bounce: {})",
                                               used, flights.size(), fmt::join(left_out, ", ")))
            << " (targets: median pre <= 5 mm, median post <= 20 mm)\n\n"
            << conv.str() << "\n"
            << fmt::format(
                   "Post-bounce error of the best convention per world axis (median of the "
                   "per-flight RMS): along the table x {} mm, across y {} mm, vertical z "
                   "{} mm; without the across part {} mm\n\n",
                   mm(best.evaluation.median_post_axes_m.x()),
                   mm(best.evaluation.median_post_axes_m.y()),
                   mm(best.evaluation.median_post_axes_m.z()),
                   mm(best.evaluation.median_post_without_y_m));
  if (cv) {
    std::cout << fmt::format(
        "Cross-validation ({} folds, flight i held out in fold i mod {}, constants fitted on the "
        "others): median pre {} mm, median post 100 ms {} mm over the {} held-out flights with a "
        "bounce (x {} / y {} / z {} mm)\n\n",
        cv->fold_constants.size(), cv->fold_constants.size(), mm(cv->held_out.median_pre_m),
        mm(cv->held_out.median_post_m), cv->held_out.flights_with_bounce,
        mm(cv->held_out.median_post_axes_m.x()), mm(cv->held_out.median_post_axes_m.y()),
        mm(cv->held_out.median_post_axes_m.z()));
  }
  Table per({"flight", "samples", "pre", "post", "rms pre (mm)", "rms post 100 ms (mm)"});
  for (const auto& f : best.evaluation.flights) {
    per.row({f.id, std::to_string(f.samples), std::to_string(f.pre_samples),
             std::to_string(f.post_samples), mm(f.rms_pre_m),
             f.has_bounce && f.post_samples ? mm(f.rms_post_m) : "-"});
  }
  std::cout << per.str();
}

}  // namespace

void addPhysicsCommand(CLI::App& app) {
  auto* physics = app.add_subcommand("physics", "Ball physics: calibration on measured flights");
  physics->require_subcommand(1);
  auto args = std::make_shared<FitArgs>();
  auto* fit = physics->add_subcommand(
      "fit", "Fit drag, Magnus, table restitution and friction on measured flights (SpinDOE set)");
  fit->add_option("--trajectories", args->trajectories,
                  "Folder with index.csv and NNN.csv files (SpinDOE format)")
      ->required()
      ->check(CLI::ExistingDirectory);
  fit->add_option("--physics", args->physics_file, "Physics YAML with the other constants");
  fit->add_flag("--json", args->json, "Print the report as JSON");
  fit->add_option("--json-file", args->json_file, "Also write the JSON report to this file");
  fit->add_option("--png", args->png, "Write a PNG overlaying measured and simulated flights")
      ->check(pngName());
  fit->add_option("--out-config", args->out_config, "Write the fitted constants as physics YAML");
  fit->add_option("--conventions", args->conventions,
                  "Spin conventions to try (as-given, negated, swapped-xy, swapped-xy-negated, "
                  "perpendicular, ignored); default all");
  fit->add_option("--threads", args->threads,
                  "Solver threads (more than 1 is faster but not bit-for-bit repeatable)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  fit->add_option(
         "--max-flights", args->max_flights,
         "Use only the first N flights listed in index.csv (the rest are not read; 0 = all)")
      ->check(nonNegative());
  fit->add_option("--max-iterations", args->max_iterations, "Solver iterations per fit")
      ->check(CLI::Range(1, 10000));
  fit->add_flag("--quiet", args->quiet, "No progress output");
  fit->add_flag("--fit-spin-rotation", args->fit_spin_rotation,
                "Also fit a rotation between the spin's frame and the world (non-convex)");
  fit->add_flag("--fit-spin-yaw", args->fit_spin_yaw,
                "Also fit a rotation of the spin's frame about the vertical axis alone");
  fit->add_option("--spin-prior", args->spin_prior,
                  "Evaluation: refine each flight's spin on its pre-bounce part with the measured "
                  "spin as a prior of this sigma (rad/s); 0 = use the measured spin as it is")
      ->capture_default_str()
      ->check(nonNegative());
  fit->add_flag("--fixed-spins", args->fixed_spins,
                "Fit: hold each flight's measured spin fixed (default: refine it, with the "
                "measured spin as a prior of --fit-spin-prior)");
  fit->add_option("--fit-spin-prior", args->fit_spin_prior,
                  "Fit: sigma (rad/s) of the measured spin as a prior on each flight's spin")
      ->capture_default_str()
      ->check(nonNegative(true));
  fit->add_option("--along-spin-prior", args->along_spin_prior,
                  "Sigma (rad/s) of both priors for the spin component along the flight's "
                  "horizontal direction, which no pre-bounce flight shows; 0 = as the others")
      ->capture_default_str()
      ->check(nonNegative());
  fit->add_option("--cross-validate", args->cross_validate,
                  "Also evaluate each flight with constants fitted without it (K folds; 0 = off)")
      ->check(CLI::Range(0, 20));
  fit->add_flag("--fit-time-scale", args->fit_time_scale, "Also fit the data's clock rate");
  fit->add_flag("--no-tilt", args->no_tilt, "Do not fit the tilt of the data's frame");
  fit->add_flag("--no-spin-scale", args->no_spin_scale, "Do not fit a factor on the spin");
  fit->add_flag("--diagnose-spin", args->diagnose_spin,
                "Also fit each flight's spin freely and relate it to the measured spin (stderr)");
  fit->callback([args] { runFit(*args); });
}

}  // namespace rallies::cli
