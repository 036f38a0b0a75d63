// rallies eval sim-vs-real: statistics of simulated event crops against the real set.
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>

#include <fmt/format.h>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"
#include "rallies/eval/crop_figure.hpp"
#include "rallies/eval/crop_stats.hpp"
#include "rallies/eval/sim_crops.hpp"
#include "rallies/io/event_crops.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/event_sensor.hpp"

namespace rallies::cli {
namespace {

constexpr double kTolerance = 0.25;  ///< simulated median active pixels within +-25 % of real

struct SimVsRealArgs {
  std::string real;
  std::string physics;
  std::string png;
  std::string aligned_png;
  std::string write_sim;
  bool json = false;
  bool md = false;
  bool sweep = false;
  bool randomise = false;
  std::string sensor_ranges;  // YAML ranges of the per-sample sensor draws (implies randomise)
  bool plain_ball = false;    // the ball without the dotted stencil
  bool calibrated = false;
  int samples = 300;
  std::uint64_t seed = 1;
  // Negative: not given (the defaults, or those of --calibrated).
  double speed_min_mps = -1;
  double speed_max_mps = -1;
  double spin_max_rps = -1;
  double contrast = -1;
  double cutoff_hz = -1;
  double cutoff_full_intensity = -1;
  double light_level = -1;
  double table_brightness = -1;
  double ball_radius_px = -1;
  int refractory_us = -1;
  double label_interval_ms = -1;
  double label_lag_ms = -1;
};

struct SimSet {
  std::string name;
  eval::SimCropOptions options;
  std::vector<eval::SimCrop> crops;
  eval::SetSummary summary;
  std::vector<eval::CropStats> stats;
  eval::AlignedMean shape;  ///< the mean crop in the frame of the motion
  eval::Quantiles image_speed_px_per_ms, radius_px, speed_mps;
  [[nodiscard]] double ratio(double real_median) const {
    return real_median > 0 ? summary.active_px.median / real_median : 0.0;
  }
};

SimSet runSim(const std::string& name, const eval::SimCropOptions& o) {
  SimSet s;
  s.name = name;
  s.options = o;
  s.crops = eval::simulateCrops(o);
  std::vector<double> speed_px, radius, speed;
  for (const auto& c : s.crops) {
    s.stats.push_back(eval::cropStats(c.crop));
    speed_px.push_back(c.image_speed_px_per_ms);
    radius.push_back(c.radius_px);
    speed.push_back(c.speed_mps);
  }
  s.summary = eval::summarise(s.stats);
  std::vector<io::EventCrop> crops;
  for (const auto& c : s.crops) crops.push_back(c.crop);
  s.shape = eval::alignedMean(crops, s.stats);
  s.image_speed_px_per_ms = eval::quantiles(speed_px);
  s.radius_px = eval::quantiles(radius);
  s.speed_mps = eval::quantiles(speed);
  return s;
}

/// The parameters the sweep varies, each alone from the settings of the run, then all of the
/// calibration together.
std::vector<std::pair<std::string, std::function<void(eval::SimCropOptions&)>>> sweepVariants() {
  using O = eval::SimCropOptions;
  return {
      {"speed 10-20 m/s",
       [](O& o) {
         o.speed_min_mps = 10;
         o.speed_max_mps = 20;
       }},
      {"speed 15-30 m/s",
       [](O& o) {
         o.speed_min_mps = 15;
         o.speed_max_mps = 30;
       }},
      {"no spin", [](O& o) { o.spin_max_rps = 0; }},
      {"threshold C = 0.15", [](O& o) { o.sensor.contrast_on = o.sensor.contrast_off = 0.15; }},
      {"threshold C = 0.35", [](O& o) { o.sensor.contrast_on = o.sensor.contrast_off = 0.35; }},
      {"threshold C = 0.5", [](O& o) { o.sensor.contrast_on = o.sensor.contrast_off = 0.5; }},
      {"cut-off 100 Hz", [](O& o) { o.sensor.cutoff_hz = 100; }},
      {"cut-off 2 kHz", [](O& o) { o.sensor.cutoff_hz = 2000; }},
      {"cut-off scales below I = 0.5", [](O& o) { o.sensor.cutoff_full_intensity = 0.5; }},
      {"refractory 1 ms", [](O& o) { o.sensor.refractory_us = 1000; }},
      {"light level 0.3", [](O& o) { o.look.light_level = 0.3; }},
      {"light level 0.3, cut-off scales below I = 0.5",
       [](O& o) {
         o.look.light_level = 0.3;
         o.sensor.cutoff_full_intensity = 0.5;
       }},
      {"table 2x brighter (less ball contrast)", [](O& o) { o.look.table_rgb *= 2.0; }},
      {"ball 2x darker (less ball contrast)", [](O& o) { o.look.ball_rgb *= 0.5; }},
      {"label interval 3.5 ms", [](O& o) { o.label_interval_us = 3500; }},
      {"label at the window's middle (lag 0.5 ms)", [](O& o) { o.label_lag_us = 500; }},
      {"sensor randomised (sim::randomise)", [](O& o) { o.randomise_sensor = true; }},
      {"calibration (eval::realCropsCalibration)", [](O& o) { o = eval::realCropsCalibration(o); }},
  };
}

std::string q3(const eval::Quantiles& q, const char* format) {
  if (q.n == 0) return "-";
  return fmt::format(fmt::runtime(std::string(format) + " / " + format + " / " + format), q.q25,
                     q.median, q.q75);
}

nlohmann::json quantilesJson(const eval::Quantiles& q) {
  return {{"n", q.n}, {"q25", q.q25}, {"median", q.median}, {"q75", q.q75}, {"mean", q.mean}};
}

nlohmann::json summaryJson(const eval::SetSummary& s) {
  return {{"crops", s.crops},
          {"empty_crops", s.empty_crops},
          {"direction_from_principal_axis", s.principal_axis},
          {"without_trail", s.without_direction},
          {"active_px", quantilesJson(s.active_px)},
          {"inside_disc_share", quantilesJson(s.inside_share)},
          {"best_disc_share", quantilesJson(s.best_disc_share)},
          {"trail_px", quantilesJson(s.trail_px)},
          {"lead_px", quantilesJson(s.lead_px)},
          {"front_share", quantilesJson(s.front_share)},
          {"best_disc_along_px", quantilesJson(s.best_disc_along_px)},
          {"centre_offset_px", quantilesJson(s.offset_px)}};
}

std::string settings(const eval::SimCropOptions& o) {
  const auto& c = o.sensor;
  const std::string cutoff =
      c.cutoff_full_intensity > 0
          ? fmt::format("{:g} Hz, proportional to the intensity below I = {:g}", c.cutoff_hz,
                        c.cutoff_full_intensity)
          : fmt::format("{:g} Hz", c.cutoff_hz);
  return fmt::format(
      "{} samples (seed {}): horizontal speed uniform {:g}-{:g} m/s, vertical +-{:g} m/s, spin "
      "0-{:g} rps about a random axis; camera straight down at {:.3f} m (f = {:g} px, ball radius "
      "{:g} px); lab A look, table colour x{:g}, light level {:g}{}; crop centred on the ball {:g} "
      "ms before the label, events of the last {:g} ms, the label {:g} ms before their end; "
      "sensor {}C = {:g}/{:g}, mismatch {:g}, "
      "cut-off {}, refractory {} us",
      o.samples, o.seed, o.speed_min_mps, o.speed_max_mps, o.vertical_speed_max_mps, o.spin_max_rps,
      eval::cameraDistance(o.focal_px, o.ball_radius_px, kBallRadiusM), o.focal_px,
      o.ball_radius_px, o.look.table_rgb.z() / sim::labLook('A').table_rgb.z(), o.look.light_level,
      o.look.ball_dots ? "" : ", plain ball (no dots)", double(o.label_interval_us) * 1e-3,
      double(o.window_us) * 1e-3, double(o.label_lag_us) * 1e-3,
      o.randomise_sensor ? "randomised around " : "", c.contrast_on, c.contrast_off,
      c.threshold_mismatch, cutoff, c.refractory_us);
}

std::string shapeLine(double distance) {
  return fmt::format(
      "Shape distance (mean absolute difference of the real and simulated mean crops in the frame "
      "of the motion, eval::alignedDistance; 0 = the same mean shape): {:.4f}",
      distance);
}

void runSimVsReal(const SimVsRealArgs& a) {
  prepareOutputFile(a.png, "--png");
  prepareOutputFile(a.aligned_png, "--aligned-png");
  if (a.samples < 1) throw UsageError("--samples must be at least 1");
  eval::SimCropOptions o;
  if (a.calibrated) o = eval::realCropsCalibration(o);
  // A command-line mistake, found before the real crops are read.
  if (a.label_lag_ms * 1e3 > double(o.window_us))
    throw UsageError(
        fmt::format("--label-lag {:g} ms: the label must lie within the {:g} ms event "
                    "window",
                    a.label_lag_ms, 1e-3 * double(o.window_us)));
  if (!a.sensor_ranges.empty())
    o.ranges = sim::parseEventSensorRanges(config::Node::loadFile(a.sensor_ranges), o.ranges);
  const auto real_crops = io::readEventCrops(a.real);
  std::vector<eval::CropStats> real_stats;
  real_stats.reserve(real_crops.size());
  for (const auto& c : real_crops) real_stats.push_back(eval::cropStats(c));
  const eval::SetSummary real = eval::summarise(real_stats);

  if (!a.physics.empty()) o.flight = physics::loadEnvironment(a.physics).flight;
  o.samples = a.samples;
  o.seed = a.seed;
  o.randomise_sensor = a.randomise || !a.sensor_ranges.empty();
  if (a.plain_ball) o.look.ball_dots = false;
  if (a.speed_min_mps >= 0) o.speed_min_mps = a.speed_min_mps;
  if (a.speed_max_mps >= 0) o.speed_max_mps = a.speed_max_mps;
  if (o.speed_max_mps < o.speed_min_mps)
    throw UsageError("--speed-max must not be below --speed-min");
  if (a.spin_max_rps >= 0) o.spin_max_rps = a.spin_max_rps;
  if (a.label_interval_ms >= 0)
    o.label_interval_us = TimeUs(std::llround(a.label_interval_ms * 1e3));
  if (a.label_lag_ms >= 0) o.label_lag_us = TimeUs(std::llround(a.label_lag_ms * 1e3));
  if (a.contrast > 0) o.sensor.contrast_on = o.sensor.contrast_off = a.contrast;
  if (a.cutoff_hz >= 0) o.sensor.cutoff_hz = a.cutoff_hz;
  if (a.cutoff_full_intensity >= 0) o.sensor.cutoff_full_intensity = a.cutoff_full_intensity;
  if (a.refractory_us >= 0) o.sensor.refractory_us = a.refractory_us;
  if (a.light_level > 0) o.look.light_level = a.light_level;
  if (a.ball_radius_px > 0) o.ball_radius_px = a.ball_radius_px;
  if (a.table_brightness > 0) o.look.table_rgb = sim::labLook('A').table_rgb * a.table_brightness;
  sim::validate(o.sensor);

  const SimSet main = runSim("as run", o);
  std::vector<SimSet> sweep;
  if (a.sweep) {
    sweep.push_back(main);
    for (const auto& [name, modify] : sweepVariants()) {
      eval::SimCropOptions v = o;
      modify(v);
      if (!a.json) std::fprintf(stderr, "sweep: %s\n", name.c_str());
      sweep.push_back(runSim(name, v));
    }
  }
  const eval::AlignedMean real_shape = eval::alignedMean(real_crops, real_stats);
  const auto shapeDistance = [&](const SimSet& set) {
    return eval::alignedDistance(real_shape, set.shape);
  };
  const double shape = shapeDistance(main);
  const double ratio = main.ratio(real.active_px.median);
  const bool pass = std::abs(ratio - 1.0) <= kTolerance;

  if (!a.png.empty()) {
    std::vector<io::EventCrop> real_pick, sim_pick;
    const std::size_t n = 8;
    for (std::size_t i = 0; i < n && !real_crops.empty(); ++i) {
      real_pick.push_back(real_crops[(2 * i + 1) * real_crops.size() / (2 * n)]);
    }
    for (std::size_t i = 0; i < n && i < main.crops.size(); ++i) {
      sim_pick.push_back(main.crops[i].crop);
    }
    eval::writeCropFigure(real_pick, sim_pick, a.png);
  }
  if (!a.aligned_png.empty()) eval::writeAlignedFigure(real_shape, main.shape, a.aligned_png);
  if (!a.write_sim.empty()) {
    std::vector<io::EventCrop> crops;
    for (const auto& c : main.crops) crops.push_back(c.crop);
    io::writeEventCrops(a.write_sim, crops);
  }

  if (a.json) {
    nlohmann::json j;
    j["real"] = summaryJson(real);
    j["real"]["folder"] = a.real;
    j["simulated"] = summaryJson(main.summary);
    j["simulated"]["settings"] = settings(o);
    j["simulated"]["image_speed_px_per_ms"] = quantilesJson(main.image_speed_px_per_ms);
    j["simulated"]["radius_px"] = quantilesJson(main.radius_px);
    j["simulated"]["speed_mps"] = quantilesJson(main.speed_mps);
    j["shape_distance"] = shape;
    // The mean shapes' profiles along the motion line (across = 0) and across it (along = 0),
    // from -half_px to +half_px: what --aligned-png plots.
    const auto profiles = [](const eval::AlignedMean& m) {
      std::vector<double> along, across;
      for (int k = -m.half_px; k <= m.half_px; ++k) {
        along.push_back(m.at(k, 0));
        across.push_back(m.at(0, k));
      }
      return nlohmann::json{{"half_px", m.half_px}, {"along", along}, {"across", across}};
    };
    j["real"]["mean_shape_profile"] = profiles(real_shape);
    j["simulated"]["mean_shape_profile"] = profiles(main.shape);
    j["target"] = {{"statistic", "median active pixels per crop"},
                   {"real", real.active_px.median},
                   {"simulated", main.summary.active_px.median},
                   {"ratio", ratio},
                   {"tolerance", kTolerance},
                   {"pass", pass}};
    for (const auto& s : sweep) {
      j["sweep"].push_back({{"variant", s.name},
                            {"settings", settings(s.options)},
                            {"ratio", s.ratio(real.active_px.median)},
                            {"shape_distance", shapeDistance(s)},
                            {"summary", summaryJson(s.summary)}});
    }
    emitJson(j);
    return;
  }

  const std::string verdict = fmt::format(
      "simulated median active pixels {:g} vs real {:g}: ratio {:.2f}, target +-{:.0f} %: {}",
      main.summary.active_px.median, real.active_px.median, ratio, 100 * kTolerance,
      pass ? "PASS" : "FAIL");
  struct Row {
    std::string name, real, sim;
  };
  const std::vector<Row> rows = {
      {"active pixels per crop", q3(real.active_px, "{:.0f}"),
       q3(main.summary.active_px, "{:.0f}")},
      {"share of active pixels inside the ball's disc (r = 8 px)", q3(real.inside_share, "{:.2f}"),
       q3(main.summary.inside_share, "{:.2f}")},
      {"share inside the best-placed disc (within 4 px of the centre)",
       q3(real.best_disc_share, "{:.2f}"), q3(main.summary.best_disc_share, "{:.2f}")},
      {"trailing length behind the disc (px)", q3(real.trail_px, "{:.1f}"),
       q3(main.summary.trail_px, "{:.1f}")},
      {"leading reach beyond the disc (px)", q3(real.lead_px, "{:.1f}"),
       q3(main.summary.lead_px, "{:.1f}")},
      {"share of the pixels near the centre that lie ahead of it", q3(real.front_share, "{:.2f}"),
       q3(main.summary.front_share, "{:.2f}")},
      {"best-placed disc's shift along the motion (px)", q3(real.best_disc_along_px, "{:.1f}"),
       q3(main.summary.best_disc_along_px, "{:.1f}")},
      {"ball centre offset from the crop centre (px)", q3(real.offset_px, "{:.1f}"),
       q3(main.summary.offset_px, "{:.1f}")},
      {"ball image speed (px/ms)", "-", q3(main.image_speed_px_per_ms, "{:.1f}")},
      {"ball radius (px)", "about 8", q3(main.radius_px, "{:.2f}")},
      {"crops (empty / direction from the principal axis)",
       fmt::format("{} ({} / {})", real.crops, real.empty_crops, real.principal_axis),
       fmt::format("{} ({} / {})", main.summary.crops, main.summary.empty_crops,
                   main.summary.principal_axis)},
  };
  if (a.md) {
    std::ostringstream os;
    os << "| statistic (q25 / median / q75) | real | simulated |\n|---|---|---|\n";
    for (const auto& r : rows) os << "| " << r.name << " | " << r.real << " | " << r.sim << " |\n";
    os << "\nSimulated: " << settings(o) << ".\n\n**Target**: " << verdict << ".\n\n"
       << shapeLine(shape) << ".\n";
    if (!sweep.empty()) {
      os << "\nOne parameter at a time (same samples and seeds):\n\n"
         << "| variant | active px (q25 / median / q75) | ratio to real | inside disc | "
            "best-placed disc | trail (px) | lead (px) | front share | offset (px) | shape "
            "distance |\n|---|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& s : sweep) {
        os << "| " << s.name << " | " << q3(s.summary.active_px, "{:.0f}") << " | "
           << fmt::format("{:.2f}", s.ratio(real.active_px.median)) << " | "
           << fmt::format("{:.2f}", s.summary.inside_share.median) << " | "
           << fmt::format("{:.2f}", s.summary.best_disc_share.median) << " | "
           << fmt::format("{:.1f}", s.summary.trail_px.median) << " | "
           << fmt::format("{:.1f}", s.summary.lead_px.median) << " | "
           << fmt::format("{:.2f}", s.summary.front_share.median) << " | "
           << fmt::format("{:.1f}", s.summary.offset_px.median) << " | "
           << fmt::format("{:.4f}", shapeDistance(s)) << " |\n";
      }
    }
    std::cout << os.str();
    return;
  }
  Table t({"statistic (q25 / median / q75)", "real", "simulated"});
  for (const auto& r : rows) t.row({r.name, r.real, r.sim});
  std::cout << "Simulated event crops against the real set " << a.real << "\n\n"
            << t.str() << "\nsimulated: " << settings(o) << "\n\n"
            << verdict << "\n"
            << shapeLine(shape) << "\n";
  if (!sweep.empty()) {
    Table s({"variant", "active px", "ratio", "inside disc", "best-placed disc", "trail (px)",
             "lead (px)", "front share", "offset (px)", "shape distance"});
    for (const auto& v : sweep) {
      s.row({v.name, q3(v.summary.active_px, "{:.0f}"),
             fmt::format("{:.2f}", v.ratio(real.active_px.median)),
             fmt::format("{:.2f}", v.summary.inside_share.median),
             fmt::format("{:.2f}", v.summary.best_disc_share.median),
             fmt::format("{:.1f}", v.summary.trail_px.median),
             fmt::format("{:.1f}", v.summary.lead_px.median),
             fmt::format("{:.2f}", v.summary.front_share.median),
             fmt::format("{:.1f}", v.summary.offset_px.median),
             fmt::format("{:.4f}", shapeDistance(v))});
    }
    std::cout << "\nOne parameter at a time (same samples and seeds):\n\n" << s.str();
  }
}

}  // namespace

void addEvalCommand(CLI::App& app) {
  auto* eval = app.add_subcommand(
      "eval", "Evaluations: the simulator against real data, tracking, the detector");
  eval->require_subcommand(1);
  auto args = std::make_shared<SimVsRealArgs>();
  auto* svr = eval->add_subcommand(
      "sim-vs-real",
      "Statistics of simulated 1 ms event crops of a flying ball against the real event crops");
  svr->add_option("--real", args->real,
                  "Folder of the real crops (crops.bin, gt.csv), e.g. "
                  "../shared/data/real/tuebingen-event-crops")
      ->required()
      ->check(CLI::ExistingDirectory);
  svr->add_option(
         "--physics", args->physics,
         "Physics YAML of the simulated crops' flights (default: the calibrated constants)")
      ->check(CLI::ExistingFile);
  svr->add_flag("--json", args->json, "Print the report as JSON");
  svr->add_flag("--md", args->md, "Print the report as markdown tables");
  svr->add_option("--png", args->png, "Write a PNG of 8 real crops above 8 simulated ones")
      ->check(pngName());
  svr->add_option("--aligned-png", args->aligned_png,
                  "Write a PNG of the mean real and simulated crop in the frame of the motion, "
                  "with their profiles along it")
      ->check(pngName());
  // The defaults of the options left unset (negative) are the simulator's, or --calibrated's.
  const eval::SimCropOptions d;
  const eval::SimCropOptions cal = eval::realCropsCalibration(d);
  svr->add_option("--samples", args->samples, "Simulated crops")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  addWholeNumberOption(svr, "--seed", args->seed, "Seed of the simulated crops");
  svr->add_option("--speed-min", args->speed_min_mps,
                  fmt::format("Lowest horizontal ball speed (m/s; default {:g})", d.speed_min_mps))
      ->check(CLI::Range(0.0, 60.0));
  svr->add_option("--speed-max", args->speed_max_mps,
                  fmt::format("Highest horizontal ball speed (m/s; default {:g})", d.speed_max_mps))
      ->check(CLI::Range(0.0, 60.0));
  svr->add_option("--spin-max", args->spin_max_rps,
                  fmt::format("Highest spin (rev/s; default {:g})", d.spin_max_rps))
      ->check(CLI::Range(0.0, 300.0));
  svr->add_option(
         "--contrast", args->contrast,
         fmt::format("Sensor thresholds C+ = C- (log units; default {:g}, calibrated {:g})",
                     d.sensor.contrast_on, cal.sensor.contrast_on))
      ->check(CLI::Range(0.001, 5.0));
  svr->add_option("--cutoff", args->cutoff_hz,
                  fmt::format("Photoreceptor cut-off (Hz, 0 = off; default {:g}, calibrated {:g})",
                              d.sensor.cutoff_hz, cal.sensor.cutoff_hz))
      ->check(CLI::Range(0.0, 1e6));
  svr->add_option("--light-level", args->light_level, "Lab light level (lab A: 1)")
      ->check(CLI::Range(0.01, 10.0));
  svr->add_option("--cutoff-full", args->cutoff_full_intensity,
                  fmt::format("Intensity at and above which the cut-off is full; below it scales "
                              "down (0 = constant cut-off; default {:g}, calibrated {:g})",
                              d.sensor.cutoff_full_intensity, cal.sensor.cutoff_full_intensity))
      ->check(CLI::Range(0.0, 1e9));
  svr->add_option("--refractory", args->refractory_us,
                  fmt::format("Sensor refractory period (us; default {})", d.sensor.refractory_us))
      ->check(CLI::Range(0, 1000000));
  svr->add_option("--ball-radius", args->ball_radius_px,
                  "Apparent ball radius the camera distance is chosen for (px; default 8)")
      ->check(CLI::Range(2.0, 20.0));
  svr->add_option("--table-brightness", args->table_brightness,
                  fmt::format("Factor on lab A's table colour (the ball's background; default 1, "
                              "calibrated {:g})",
                              eval::kRealCropsTableBrightness))
      ->check(CLI::Range(0.01, 20.0));
  svr->add_option(
         "--label-interval", args->label_interval_ms,
         fmt::format("The crop is centred on the ball this long before the label (ms; "
                     "default {:g}, calibrated {:g})",
                     1e-3 * double(d.label_interval_us), 1e-3 * double(cal.label_interval_us)))
      ->check(CLI::Range(0.0, 5.0));
  svr->add_option("--label-lag", args->label_lag_ms,
                  fmt::format("The label is the ball this long before the end of the event window "
                              "(ms; 0: at its end; at most the window's 1 ms; default {:g}, "
                              "calibrated {:g})",
                              1e-3 * double(d.label_lag_us), 1e-3 * double(cal.label_lag_us)))
      ->check(CLI::Range(0.0, 5.0));
  svr->add_flag("--calibrated", args->calibrated,
                "Start from the settings calibrated on the real set (eval::realCropsCalibration); "
                "the options above override them");
  svr->add_flag("--randomise", args->randomise, "Draw the sensor per sample (sim::randomise)");
  svr->add_flag("--plain-ball", args->plain_ball,
                "A plain ball, without the dotted ball's stencil (the real set's ball carries "
                "none)");
  svr->add_option("--sensor-ranges", args->sensor_ranges,
                  "YAML file of [low, high] ranges of the per-sample sensor draws (keys of "
                  "sim::parseEventSensorRanges; keys left out keep the calibration's ranges); "
                  "implies --randomise")
      ->check(CLI::ExistingFile);
  svr->add_flag("--sweep", args->sweep,
                "Also vary one parameter at a time (speed, threshold, cut-off, light, contrast)");
  svr->add_option("--write-sim", args->write_sim,
                  "Write the simulated crops to this folder (crops.bin, gt.csv)");
  svr->callback([args] { runSimVsReal(*args); });
  addEvalTrackingCommand(*eval);
  addEvalDetectorCommands(*eval);
  addEvalBaselinesCommands(*eval);
  addEvalRealCropsCommand(*eval);
}

}  // namespace rallies::cli
