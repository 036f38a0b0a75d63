// rallies eval tracking: bounce prediction with the EKF (the paper's Table VI layout and Fig. 4).
#include <fmt/format.h>

#include <algorithm>
#include <iostream>

#include "commands.hpp"
#include "model_loading.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/eval/detector_bounces.hpp"
#include "rallies/eval/tracking_eval.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/track/init.hpp"

namespace rallies::cli {

namespace {

struct TrackingArgs {
  std::string lab = "A";
  std::string preset = "elite";
  std::uint64_t seed = 1;
  std::size_t segments = 100;
  double rate_hz = 400;
  double mismatch = 0.05;
  double pixel_noise_px = 0.6;
  double velocity_noise_px_per_ms = 0.74;
  double spin_prior_radps = track::InitConfig{}.spin_prior_radps;
  std::string real;
  std::string png;
  bool json = false;
  bool md = false;
  bool quiet = false;
};

// Statistics of no prediction at all are null, not 0.
nlohmann::json toJson(const eval::BounceErrors& b) {
  const auto stat = [&](double v) { return b.n > 0 ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"error_cm_mean", stat(b.error_cm_mean)},
          {"error_cm_std", stat(b.error_cm_std)},
          {"rmse_cm", stat(b.rmse_cm)},
          {"dt_ms_mean", stat(b.dt_ms_mean)},
          {"dt_ms_std", stat(b.dt_ms_std)},
          {"n", b.n},
          {"failed", b.failed}};
}

// A bounce cell's error and timing; one prediction has no spread, none is "-".
std::string errText(const eval::BounceErrors& b) {
  return meanPm(b.error_cm_mean, b.error_cm_std, std::size_t(b.n), 1);
}
std::string dtText(const eval::BounceErrors& b) {
  return meanPm(b.dt_ms_mean, b.dt_ms_std, std::size_t(b.n), 1, true);
}

std::string cell(const eval::BounceErrors& b) {
  if (b.n == 0) return "-";
  return fmt::format("{} cm, {} ms", errText(b), dtText(b));
}

// The options of `a` that differ from their defaults (beyond those always printed), for the
// markdown's command line, so that it reproduces the run.
std::string nonDefaultOptions(const TrackingArgs& a) {
  const TrackingArgs d;
  std::string out;
  if (a.rate_hz != d.rate_hz) out += fmt::format(" --rate {}", a.rate_hz);
  if (a.mismatch != d.mismatch) out += fmt::format(" --mismatch {}", a.mismatch);
  if (a.spin_prior_radps != d.spin_prior_radps)
    out += fmt::format(" --spin-prior {}", a.spin_prior_radps);
  return out;
}

void run(const TrackingArgs& a) {
  prepareOutputFile(a.png, "--png");
  if (a.lab != "A" && a.lab != "B") throw UsageError("--lab must be A or B, got '" + a.lab + "'");
  const std::filesystem::path config_dir = RALLIES_CONFIG_DIR;
  eval::TrackingEvalConfig cfg;
  cfg.rig = loadRig(config_dir / (a.lab == "A" ? "lab_a.yaml" : "lab_b.yaml"));
  cfg.preset = sim::loadPreset(sim::resolvePreset(a.preset, config_dir));
  cfg.seed = a.seed;
  cfg.segments = a.segments;
  cfg.rate_hz = a.rate_hz;
  cfg.mismatch = a.mismatch;
  cfg.pixel_sigma_px = a.pixel_noise_px;
  cfg.velocity_sigma_px_per_ms = a.velocity_noise_px_per_ms;
  cfg.init.spin_prior_radps = a.spin_prior_radps;
  Progress bar("eval tracking", 1.0, !a.quiet && !a.json && !a.md);
  const auto res = eval::evaluateTracking(cfg, [&](double f) { bar.update(f); });
  bar.finish();
  std::optional<eval::RealFlightEval> real;
  std::optional<eval::RealFlightEval> real_spin;
  if (!a.real.empty()) {
    const auto flights = io::readSpinDoeTrajectories(a.real);
    real = eval::evaluateRealFlights(flights, cfg.environment, {50, 100, 150}, 20.0, 0.003, cfg.ekf,
                                     0.02, 0.0, cfg.init);
    real_spin = eval::evaluateRealFlights(flights, cfg.environment, {50, 100, 150}, 20.0, 0.003,
                                          cfg.ekf, 0.02, 10.0, cfg.init);
  }
  if (!a.png.empty()) eval::drawRateStudy(res, a.png);
  const eval::MeasurementSource sources[eval::kMeasurementSources] = {
      eval::MeasurementSource::EventPositionVelocity, eval::MeasurementSource::EventPosition,
      eval::MeasurementSource::FramePosition, eval::MeasurementSource::EventPositionVelocitySpin};
  if (a.json) {
    nlohmann::json j{{"segments", res.segments},
                     {"lab", a.lab},
                     {"preset", a.preset},
                     {"seed", a.seed},
                     {"rate_hz", a.rate_hz},
                     {"mismatch", a.mismatch},
                     {"pixel_noise_px", a.pixel_noise_px},
                     {"velocity_noise_px_per_ms", a.velocity_noise_px_per_ms},
                     {"spin_prior_radps", a.spin_prior_radps},
                     {"real", a.real.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.real)},
                     {"wall_s", res.wall_s}};
    for (int s = 0; s < eval::kMeasurementSources; ++s) {
      for (std::size_t i = 0; i < res.init_ms.size(); ++i)
        for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) {
          auto c = toJson(res.table[std::size_t(s)][i][h]);
          c["source"] = eval::toString(sources[s]);
          c["init_ms"] = res.init_ms[i];
          c["horizon_ms"] = res.horizons_ms[h];
          j["table"].push_back(c);
        }
    }
    for (const auto& r : res.rates)
      j["rates"].push_back({{"rate_hz", r.rate_hz},
                            {"position_velocity", toJson(r.position_velocity)},
                            {"position", toJson(r.position)}});
    if (real) {
      j["real"]["flights"] = real->flights;
      j["real"]["usable"] = real->usable;
      j["real"]["position_sigma_m"] = real->position_sigma_m;
      for (std::size_t h = 0; h < real->horizons_ms.size(); ++h) {
        auto c = toJson(real->errors[h]);
        c["horizon_ms"] = real->horizons_ms[h];
        j["real"]["horizons"].push_back(c);
        auto cs = toJson(real_spin->errors[h]);
        cs["horizon_ms"] = real_spin->horizons_ms[h];
        j["real"]["horizons_with_measured_spin"].push_back(cs);
      }
    }
    emitJson(j);
    return;
  }
  const auto idx = [](const std::vector<double>& v, double x) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (v[i] == x) return i;
    return v.size();
  };
  const std::size_t i10 = idx(res.init_ms, 10.0), h100 = idx(res.horizons_ms, 100.0);
  if (a.md) {
    std::cout << fmt::format(
        "Command: `rallies eval tracking --lab {} --preset {} --segments {} --seed {} "
        "--pixel-noise {} --velocity-noise {}{} --md{}` ({} segments with a table bounce; "
        "event-camera measurements at {:.0f} Hz; truth drag and Magnus off by {:.0f} %; spin "
        "measurements with {:.0f} rad/s noise per axis; {:.0f} s)\n\n",
        a.lab, a.preset, a.segments, a.seed, a.pixel_noise_px, a.velocity_noise_px_per_ms,
        nonDefaultOptions(a), a.real.empty() ? "" : " --real " + a.real, res.segments, a.rate_hz,
        100 * a.mismatch, cfg.spin_sigma_radps, res.wall_s);
    std::cout
        << "| measurements | bounce error, 100 ms ahead (cm) | Delta T (ms) | paper: RMSE (cm) | "
           "paper: Delta T (ms) |\n|---|---|---|---|---|\n";
    const char* paper[eval::kMeasurementSources][2] = {
        {"7.7", "+-23"}, {"12.1", "+-36"}, {"-", "-"}, {"-", "-"}};
    for (int s = 0; s < eval::kMeasurementSources; ++s) {
      if (i10 >= res.init_ms.size() || h100 >= res.horizons_ms.size()) break;
      const auto& b = res.table[std::size_t(s)][i10][h100];
      std::cout << fmt::format(
          "| {} | {} | {} | {} | {} |\n", eval::toString(sources[s]),
          b.n ? fmt::format("{} (RMSE {:.1f})", errText(b), b.rmse_cm) : "- (no prediction)",
          dtText(b), paper[s][0], paper[s][1]);
    }
    std::cout << "\nBounce error (cm, mean +- std) by initialisation interval and horizon:\n\n| "
                 "measurements | init (ms) |";
    for (double h : res.horizons_ms) std::cout << fmt::format(" {:.0f} ms |", h);
    std::cout << "\n|---|---|";
    for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) std::cout << "---|";
    std::cout << "\n";
    for (int s = 0; s < eval::kMeasurementSources; ++s)
      for (std::size_t i = 0; i < res.init_ms.size(); ++i) {
        std::cout << fmt::format("| {} | {:.0f} |", eval::toString(sources[s]), res.init_ms[i]);
        for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) {
          const auto& b = res.table[std::size_t(s)][i][h];
          std::cout << " " << errText(b) << " |";
        }
        std::cout << "\n";
      }
    std::cout
        << "\nUpdate rate (10 ms initialisation, 100 ms ahead):\n\n| rate (Hz) | pos + vel (cm) "
           "| pos + vel Delta T (ms) | pos only (cm) | pos only Delta T (ms) |\n"
           "|---|---|---|---|---|\n";
    const auto mdCells = [](const eval::BounceErrors& b) {
      return fmt::format(" {} | {} |", errText(b), dtText(b));
    };
    for (const auto& r : res.rates)
      std::cout << fmt::format("| {:.0f} |{}{}\n", r.rate_hz, mdCells(r.position_velocity),
                               mdCells(r.position));
    if (real) {
      std::cout << fmt::format(
          "\nReal SpinDOE flights ({} of {} usable; measured positions with sigma {:.1f} mm "
          "assumed; 20 ms initialisation; with spin: the measured spin as a measurement, 10 rad/s "
          "per axis):\n\n| horizon (ms) | positions: bounce error (cm) | Delta T (ms) | "
          "positions + spin: bounce error (cm) | Delta T (ms) | n | n with spin |\n"
          "|---|---|---|---|---|---|---|\n",
          real->usable, real->flights, 1e3 * real->position_sigma_m);
      for (std::size_t h = 0; h < real->horizons_ms.size(); ++h) {
        const auto& b = real->errors[h];
        const auto& w = real_spin->errors[h];
        std::cout << fmt::format("| {:.0f} | {} | {} | {} | {} | {} | {} |\n", real->horizons_ms[h],
                                 errText(b), dtText(b), errText(w), dtText(w), b.n, w.n);
      }
    }
    return;
  }
  std::cout << fmt::format(
      "{} segments with a table bounce (computed in {:.1f} s); errors as mean +- std over the "
      "segments; failed: segments without a prediction (too few measurements, no bounce "
      "predicted)\n\n",
      res.segments, res.wall_s);
  Table t({"measurements", "init (ms)", "horizon (ms)", "bounce error, Delta T", "RMSE (cm)",
           "failed"});
  for (int s = 0; s < eval::kMeasurementSources; ++s)
    for (std::size_t i = 0; i < res.init_ms.size(); ++i)
      for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) {
        const auto& b = res.table[std::size_t(s)][i][h];
        t.row({eval::toString(sources[s]), fmt::format("{:.0f}", res.init_ms[i]),
               fmt::format("{:.0f}", res.horizons_ms[h]), cell(b),
               b.n ? fmt::format("{:.1f}", b.rmse_cm) : "-", std::to_string(b.failed)});
      }
  std::cout << t.str() << "\n";
  std::cout << "update rate (10 ms initialisation, 100 ms ahead; its own noise draws, so its 400 "
               "Hz row differs from the table's 10 ms / 100 ms cell by them)\n";
  Table r({"rate (Hz)", "position + velocity", "failed", "position only", "failed"});
  for (const auto& p : res.rates)
    r.row({fmt::format("{:.0f}", p.rate_hz), cell(p.position_velocity),
           std::to_string(p.position_velocity.failed), cell(p.position),
           std::to_string(p.position.failed)});
  std::cout << r.str();
  if (real) {
    Table rt({"real flights: horizon (ms)", "positions: bounce error, Delta T", "n", "failed",
              "positions + measured spin", "n", "failed"});
    for (std::size_t h = 0; h < real->horizons_ms.size(); ++h) {
      const auto& b = real->errors[h];
      const auto& w = real_spin->errors[h];
      rt.row({fmt::format("{:.0f}", real->horizons_ms[h]), cell(b), std::to_string(b.n),
              std::to_string(b.failed), cell(w), std::to_string(w.n), std::to_string(w.failed)});
    }
    std::cout << fmt::format("\nreal SpinDOE flights: {} of {} usable\n", real->usable,
                             real->flights)
              << rt.str();
  }
}

struct DetectorBouncesArgs {
  std::string backend = "opencv";
  std::vector<std::string> recordings;
  std::string model;
  std::string placement = "truth";
  std::vector<double> init_ms{10};
  std::vector<double> horizons_ms{50, 100};
  double mismatch = 0.05;
  std::string physics;
  std::uint64_t seed = 1;
  int threads = 2;
  bool json = false;
  bool md = false;
  bool quiet = false;
};

// Each initialisation interval and horizon once: a value given twice would be a column twice,
// each with its own draws of the stand-in's noise.
void requireDistinct(const std::vector<double>& values, const char* option) {
  for (std::size_t i = 0; i < values.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (values[i] == values[k])
        throw UsageError(fmt::format("{}: {:g} is given twice", option, values[i]));
}

void runDetectorBounces(const DetectorBouncesArgs& a) {
  requireDistinct(a.init_ms, "--init-ms");
  requireDistinct(a.horizons_ms, "--horizons-ms");
  detect::Detector model = loadModel(a.model, a.backend, a.threads);
  if (model.config().in_channels != 2)
    throw Error(a.model + ": recordings need a 2-channel surface model");
  const auto recs = expandRecordings(a.recordings);
  eval::DetectorBounceConfig cfg;
  cfg.init_ms = a.init_ms;
  cfg.horizons_ms = a.horizons_ms;
  cfg.mismatch = a.mismatch;
  if (!a.physics.empty()) cfg.measure.environment = physics::loadEnvironment(a.physics);
  cfg.seed = a.seed;
  cfg.measure.placement = eval::parseCropPlacement(a.placement);
  Progress bar("eval detector-bounces", 1.0, !a.quiet && !a.json && !a.md);
  const auto res =
      eval::evaluateDetectorBounces(model, recs, cfg, [&bar](double f) { bar.update(f); });
  bar.finish();
  constexpr eval::DetectorBounceSource sources[eval::kDetectorBounceSources] = {
      eval::DetectorBounceSource::DetectorPositionVelocity,
      eval::DetectorBounceSource::DetectorPosition,
      eval::DetectorBounceSource::StandInPositionVelocity,
      eval::DetectorBounceSource::StandInPosition};
  if (a.json) {
    nlohmann::json j{{"model", a.model},
                     {"backend", a.backend},
                     {"recordings", res.recordings},
                     {"segments", res.segments},
                     {"measurements", res.measurements},
                     {"position_error_mm",
                      {{"mean", res.position_error_mm.mean},
                       {"std", res.position_error_mm.std},
                       {"median", res.median_position_error_mm}}},
                     {"velocity_error_mps",
                      {{"mean", res.velocity_error_mps.mean}, {"std", res.velocity_error_mps.std}}},
                     {"mismatch", a.mismatch},
                     {"placement", a.placement},
                     {"searches", res.searches},
                     {"wall_s", res.wall_s}};
    for (int s = 0; s < eval::kDetectorBounceSources; ++s)
      for (std::size_t i = 0; i < res.init_ms.size(); ++i)
        for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) {
          nlohmann::json row = toJson(res.table[std::size_t(s)][i][h]);
          row["source"] = eval::toString(sources[s]);
          row["init_ms"] = res.init_ms[i];
          row["horizon_ms"] = res.horizons_ms[h];
          j["cells"].push_back(row);
        }
    for (const auto& rp : res.rates) {
      nlohmann::json row{{"rate_hz", rp.rate_hz}};
      for (int s = 0; s < eval::kDetectorBounceSources; ++s)
        row[eval::toString(sources[s])] = toJson(rp.errors[std::size_t(s)]);
      j["rates"].push_back(row);
    }
    emitJson(j);
    return;
  }
  const auto join = [](const std::vector<double>& v) {
    std::string out;
    for (double x : v) out += fmt::format("{}{:g}", out.empty() ? "" : " ", x);
    return out;
  };
  if (a.md) {
    std::string args;
    for (const auto& r : a.recordings) args += " " + r;
    std::cout << fmt::format(
        "Command: `rallies eval detector-bounces{} --model {} --placement {} --init-ms {} "
        "--horizons-ms {}{} --md` ({} recordings, {} table bounces with at least {:g} ms of flight "
        "before them; crops placed {}; {} detector measurements in {} ticks at 400 Hz, 3D "
        "position error {:.1f} +- {:.1f} mm (median {:.1f}), velocity error {:.2f} +- {:.2f} "
        "m/s; the filter's drag and Magnus off by {:.0f} %; {:.0f} s)\n\n",
        args, a.model, a.placement, join(a.init_ms), join(a.horizons_ms),
        (a.physics.empty() ? std::string() : " --physics " + a.physics) +
            (a.mismatch != DetectorBouncesArgs{}.mismatch
                 ? fmt::format(" --mismatch {}", a.mismatch)
                 : std::string()) +
            (a.seed != DetectorBouncesArgs{}.seed ? fmt::format(" --seed {}", a.seed)
                                                  : std::string()),
        res.recordings, res.segments, res.min_flight_ms,
        a.placement == "truth"
            ? std::string("around the true ball plus up to 12 px of error")
            : fmt::format("where the tracker predicts the ball ({} full-frame searches)",
                          res.searches),
        res.measurements, res.ticks, res.position_error_mm.mean, res.position_error_mm.std,
        res.median_position_error_mm, res.velocity_error_mps.mean, res.velocity_error_mps.std,
        100 * a.mismatch, res.wall_s);
    std::cout << "| measurements | init (ms) |";
    for (double h : res.horizons_ms) std::cout << fmt::format(" {:.0f} ms ahead |", h);
    std::cout << "\n|---|---|";
    for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) std::cout << "---|";
    std::cout << "\n";
    for (int s = 0; s < eval::kDetectorBounceSources; ++s)
      for (std::size_t i = 0; i < res.init_ms.size(); ++i) {
        std::cout << fmt::format("| {} | {:g} |", eval::toString(sources[s]), res.init_ms[i]);
        for (std::size_t h = 0; h < res.horizons_ms.size(); ++h) {
          const auto& b = res.table[std::size_t(s)][i][h];
          std::cout << (b.n ? fmt::format(" {} cm (RMSE {:.1f}), {} ms, n {} |", errText(b),
                                          b.rmse_cm, dtText(b), b.n)
                            : std::string(" - |"));
        }
        std::cout << "\n";
      }
    if (!res.rates.empty()) {
      std::cout << "\nUpdate rate (every n-th detector tick; 10 ms initialisation, 100 ms ahead; "
                   "bounce error in cm, Delta T in ms):\n\n| rate (Hz) |";
      for (const auto& src : sources) std::cout << " " << eval::toString(src) << " |";
      std::cout << "\n|---|";
      for (int s = 0; s < eval::kDetectorBounceSources; ++s) std::cout << "---|";
      std::cout << "\n";
      for (const auto& rp : res.rates) {
        std::cout << fmt::format("| {:.0f} |", rp.rate_hz);
        for (const auto& b : rp.errors)
          std::cout << (b.n ? fmt::format(" {}, {} |", errText(b), dtText(b))
                            : std::string(" - |"));
        std::cout << "\n";
      }
    }
    return;
  }
  std::vector<std::string> header{"measurements", "init (ms)"};
  for (double h : res.horizons_ms) header.push_back(fmt::format("{:g} ms ahead", h));
  Table t(header);
  for (int s = 0; s < eval::kDetectorBounceSources; ++s)
    for (std::size_t i = 0; i < res.init_ms.size(); ++i) {
      std::vector<std::string> row{eval::toString(sources[s]), fmt::format("{:g}", res.init_ms[i])};
      for (std::size_t h = 0; h < res.horizons_ms.size(); ++h)
        row.push_back(cell(res.table[std::size_t(s)][i][h]));
      t.row(row);
    }
  Table rt(
      {"rate (Hz)", "detector pos + vel", "detector pos", "stand-in pos + vel", "stand-in pos"});
  for (const auto& rp : res.rates) {
    std::vector<std::string> row{fmt::format("{:.0f}", rp.rate_hz)};
    for (const auto& b : rp.errors) row.push_back(cell(b));
    rt.row(row);
  }
  std::cout << fmt::format(
                   "{} recording{}, {} table bounce{}, {} detector measurements (3D position {} "
                   "mm, median {})\n\n",
                   res.recordings, res.recordings == 1 ? "" : "s", res.segments,
                   res.segments == 1 ? "" : "s", res.measurements,
                   meanPm(res.position_error_mm.mean, res.position_error_mm.std,
                          res.position_error_mm.n, 1),
                   res.measurements ? fmt::format("{:.1f}", res.median_position_error_mm) : "-")
            << t.str();
  if (!res.rates.empty())
    std::cout << "\nupdate rate (10 ms initialisation, 100 ms ahead)\n" << rt.str();
}

}  // namespace

void addEvalTrackingCommand(CLI::App& eval) {
  auto a = std::make_shared<TrackingArgs>();
  auto* c = eval.add_subcommand("tracking",
                                "Bounce prediction with the EKF: position + velocity against "
                                "position only, update-rate study, real flights");
  c->add_option("--lab", a->lab, "Lab: A or B")->capture_default_str();
  c->add_option("--preset", a->preset,
                "Rally preset: elite, amateur, robot, launcher (a ball launcher) or a YAML file")
      ->capture_default_str();
  addWholeNumberOption(c, "--seed", a->seed, "Seed of the rallies and the measurement noise");
  c->add_option("--segments", a->segments, "Segments with a table bounce")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  c->add_option("--rate", a->rate_hz, "Event-camera measurement rate (Hz)")
      ->check(CLI::Range(10.0, 10000.0))
      ->capture_default_str();
  c->add_option("--mismatch", a->mismatch,
                "Share by which the truth's drag (up) and Magnus (down) constants differ")
      ->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  c->add_option("--pixel-noise", a->pixel_noise_px,
                "Detection noise per axis, Gaussian (px; the default gives the paper's mean "
                "localisation error, 0.75 px; the triangulation weighs the cameras by it)")
      ->check(CLI::Range(1e-3, 100.0))
      ->capture_default_str();
  // Above 0 too: the filter weighs the velocity measurements by it, and none without noise
  // would be a different filter (the velocity rows would silently equal the position-only ones).
  c->add_option("--velocity-noise", a->velocity_noise_px_per_ms,
                "Image-velocity noise per axis, Gaussian (px/ms; the default gives the paper's "
                "mean velocity error, 0.93 px/ms)")
      ->check(CLI::Range(1e-3, 100.0))
      ->capture_default_str();
  c->add_option("--spin-prior", a->spin_prior_radps,
                "The filter's initial spin prior, standard deviation per axis (rad/s)")
      ->check(CLI::Range(1.0, 10000.0))
      ->capture_default_str();
  c->add_option(
       "--real", a->real,
       "Also predict the bounces of real flights (../shared/data/real/spindoe-trajectories)")
      ->check(CLI::ExistingDirectory);
  c->add_option("--png", a->png, "Write the update-rate figure")->check(pngName());
  c->add_flag("--json", a->json, "Print JSON");
  c->add_flag("--md", a->md, "Print markdown tables (docs/results.md)");
  c->add_flag("--quiet", a->quiet, "No progress bar");
  c->callback([a] { run(*a); });

  auto d = std::make_shared<DetectorBouncesArgs>();
  auto* dc = eval.add_subcommand(
      "detector-bounces",
      "Bounce prediction from the learned detector's measurements on simulated recordings, "
      "beside the Gaussian stand-in of `eval tracking` on the same bounces");
  dc->add_option("recordings", d->recordings, "Recordings or data-set folders")->required();
  dc->add_option("--model", d->model, "Model file (2-channel surface)")->required();
  dc->add_option("--init-ms", d->init_ms, "Initialisation intervals (ms)")
      ->check(CLI::Range(2.5, 500.0))
      ->capture_default_str();
  dc->add_option("--horizons-ms", d->horizons_ms, "Prediction horizons (ms before the bounce)")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  dc->add_option("--mismatch", d->mismatch,
                 "Share by which the filter's drag (down) and Magnus (up) constants differ from "
                 "the recordings'")
      ->check(CLI::Range(0.0, 0.5));
  dc->add_option("--placement", d->placement,
                 "Crops around the true ball plus an error (truth) or where the tracker predicts "
                 "it, with full-frame searches when lost (tracker)")
      ->check(CLI::IsMember({"truth", "tracker"}))
      ->capture_default_str();
  dc->add_option(
        "--physics", d->physics,
        "Physics YAML the recordings were simulated with (default: the calibrated constants)")
      ->check(CLI::ExistingFile);
  addWholeNumberOption(dc, "--seed", d->seed, "Seed of the stand-in measurement noise");
  addThreadsOption(dc, d->threads);
  addBackendOption(dc, d->backend);
  dc->add_flag("--json", d->json, "Print JSON");
  dc->add_flag("--md", d->md, "Print the markdown table of docs/results.md");
  dc->add_flag("--quiet", d->quiet, "No progress bar");
  dc->callback([d] { runDetectorBounces(*d); });
}

}  // namespace rallies::cli
