// rallies simulate: writes simulated recordings (one folder per rally).
#include <fmt/format.h>

#include <iostream>
#include <limits>
#include <optional>

#include "commands.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {
namespace {

/// A factor, or a LOW HIGH range to draw it from, and the times its option was given: the same
/// option twice would otherwise read as a range.
struct FactorOption {
  std::vector<double> values;
  int given = 0;
};

/// Adds `name` taking 1 or 2 values in [0.05, hi] into `f`, counting its occurrences (the
/// callback runs at each: trigger_on_parse).
void addFactorOption(CLI::App* c, const std::string& name, FactorOption& f, const std::string& help,
                     double hi) {
  c->add_option_function<std::vector<double>>(
       name,
       [&f](const std::vector<double>& v) {
         f.values = v;
         ++f.given;
       },
       help)
      ->expected(1, 2)
      ->trigger_on_parse()
      ->check(CLI::Range(0.05, hi));
}

struct SimulateArgs {
  std::string lab = "A";
  std::string rig;
  std::string preset = "elite";
  std::string physics;
  std::string out;
  std::string events = "evt3";
  std::string raw_version = "evt3";
  std::vector<std::string> cameras;
  std::vector<std::string> frame_cameras;
  std::size_t rallies = 1;
  std::size_t first = 0;
  std::uint64_t seed = 1;
  int jobs = 2;
  double max_duration_s = 0;
  bool no_randomise = false;
  FactorOption light_scale;
  FactorOption ball_brightness;
  bool randomise_look = false;
  bool randomise_light = false;
  std::vector<double> light_dir;
  std::optional<double> ambient;
  std::string sensor_ranges;
  bool frames = false;
  bool no_slow_tiles = false;
  bool legacy_racket_handover = false;
  bool json = false;
  bool quiet = false;
};

void run(const SimulateArgs& a) {
  if (a.rallies > 0 && a.first > std::numeric_limits<std::size_t>::max() - (a.rallies - 1))
    throw UsageError(fmt::format("--first {} with --rallies {} runs past the largest rally index",
                                 a.first, a.rallies));
  if (a.lab != "A" && a.lab != "B") throw UsageError("--lab must be A or B, got '" + a.lab + "'");
  const std::filesystem::path config_dir = RALLIES_CONFIG_DIR;
  sim::RecordingConfig cfg;
  cfg.lab = a.lab[0];
  cfg.rig = loadRig(a.rig.empty() ? config_dir / (a.lab == "A" ? "lab_a.yaml" : "lab_b.yaml")
                                  : std::filesystem::path(a.rig));
  cfg.preset_name = a.preset;
  cfg.preset = sim::loadPreset(sim::resolvePreset(a.preset, config_dir));
  cfg.environment =
      a.physics.empty() ? physics::Environment{} : physics::loadEnvironment(a.physics);
  if (!a.physics.empty()) sim::requireIttfTable(cfg.environment, a.physics);
  cfg.seed = a.seed;
  cfg.randomise_sensor = !a.no_randomise;
  cfg.randomise_look = a.randomise_look;
  cfg.randomise_light = a.randomise_light;
  // Checked by writeRecording before it writes anything.
  if (!a.light_dir.empty()) cfg.light_dir = Vec3(a.light_dir[0], a.light_dir[1], a.light_dir[2]);
  cfg.ambient = a.ambient;
  if (a.randomise_light && (cfg.light_dir || cfg.ambient))
    throw UsageError("--randomise-light draws the light: it excludes --light-dir and --ambient");
  // VALUE or LOW HIGH: a fixed factor or the range one is drawn from per rally.
  const auto factorRange = [](const char* option, const FactorOption& f, double& lo, double& hi) {
    if (f.given > 1)
      throw UsageError(
          fmt::format("{} is given {} times: give one factor, or LOW HIGH once", option, f.given));
    if (f.values.empty()) return;
    lo = f.values.front();
    hi = f.values.back();
    if (lo > hi)
      throw Error(fmt::format("{} {} {}: the low end is above the high end", option, lo, hi));
  };
  factorRange("--light-scale", a.light_scale, cfg.light_scale_lo, cfg.light_scale_hi);
  factorRange("--ball-brightness", a.ball_brightness, cfg.ball_brightness_lo,
              cfg.ball_brightness_hi);
  if (!a.sensor_ranges.empty()) {
    if (a.no_randomise) throw UsageError("--sensor-ranges and --no-randomise exclude each other");
    cfg.ranges = sim::parseEventSensorRanges(config::Node::loadFile(a.sensor_ranges),
                                             sim::labSensorRanges(cfg.lab));
  }
  cfg.event_options.slow_tiles = !a.no_slow_tiles;
  cfg.racket_handover = a.legacy_racket_handover ? sim::RacketTimeline::Handover::Legacy
                                                 : sim::RacketTimeline::Handover::Blended;
  cfg.event_cameras = a.cameras;
  cfg.max_duration_s = a.max_duration_s;
  cfg.frames = a.frames || !a.frame_cameras.empty();
  cfg.frame_cameras = a.frame_cameras;
  cfg.threads = a.jobs;
  cfg.version = RALLIES_VERSION;
  if (a.events == "evt3" || a.events == "raw") {
    cfg.event_files = sim::EventFileKind::Evt3;
  } else if (a.events == "hdf5") {
    cfg.event_files = sim::EventFileKind::Hdf5;
  } else if (a.events == "both") {
    cfg.event_files = sim::EventFileKind::Both;
  } else {
    throw UsageError("--events must be evt3 (or raw), hdf5 or both, got '" + a.events + "'");
  }
  if (a.raw_version == "evt3") {
    cfg.raw_version = sim::RawVersion::Evt3;
  } else if (a.raw_version == "evt2") {
    cfg.raw_version = sim::RawVersion::Evt2;
  } else if (a.raw_version == "evt21") {
    cfg.raw_version = sim::RawVersion::Evt21;
  } else {
    cfg.raw_version = sim::RawVersion::Evt21Legacy;
  }
  if (cfg.raw_version != sim::RawVersion::Evt3 && cfg.event_files == sim::EventFileKind::Hdf5)
    throw UsageError("--raw-version is for RAW files; --events hdf5 writes none");
  // Before anything is written: the cameras asked for are the rig's, of their kind, and --out
  // can be a folder.
  // A name the rig lacks is a mistake on the command line (exit 2), as a wrong kind is.
  const auto cameraKind = [&](const std::string& option, const std::string& name) {
    std::string names;
    for (const CameraModel& m : cfg.rig.cameras) {
      if (m.name == name) return m.kind;
      names += (names.empty() ? "" : ", ") + m.name;
    }
    throw UsageError(option + " " + name + ": rig '" + cfg.rig.name +
                     "' has no camera of that name (it has " + names + ")");
  };
  requireDistinct(a.cameras, "--cameras");
  requireDistinct(a.frame_cameras, "--frame-cameras");
  for (const auto& name : a.cameras)
    if (cameraKind("--cameras", name) != CameraKind::Event)
      throw UsageError("--cameras " + name + ": a frame camera (give it to --frame-cameras)");
  for (const auto& name : a.frame_cameras)
    if (cameraKind("--frame-cameras", name) != CameraKind::Frame)
      throw UsageError("--frame-cameras " + name + ": an event camera (give it to --cameras)");
  if (std::filesystem::exists(a.out) && !std::filesystem::is_directory(a.out))
    throw UsageError("--out " + a.out + " is a file: give a folder for the recordings");
  // A failed simulation leaves no folder behind (writeRecording removes its rally's): nor the
  // --out folder it made, while that holds nothing.
  const bool out_existed = std::filesystem::exists(a.out);
  struct RemoveNewEmptyFolder {
    const std::string& dir;
    bool armed;
    ~RemoveNewEmptyFolder() {
      std::error_code ec;
      if (armed && std::filesystem::is_empty(dir, ec)) std::filesystem::remove(dir, ec);
    }
  } cleanup{a.out, !out_existed};
  Progress bar("simulate", double(a.rallies), !a.quiet);
  nlohmann::json j;
  j["out"] = a.out;
  Table table({"recording", "duration (s)", "shots", "max shot speed (m/s)", "events (M)",
               "mean rate (Mev/s per camera)", "wall (s)"});
  for (std::size_t k = 0; k < a.rallies; ++k) {
    cfg.rally_index = a.first + k;
    const auto dir = std::filesystem::path(a.out) / fmt::format("rally_{:05d}", cfg.rally_index);
    const auto s = sim::writeRecording(cfg, dir, [&](double f) { bar.update(double(k) + f); });
    std::uint64_t events = 0;
    double rate = 0;
    nlohmann::json cams;
    for (const auto& c : s.cameras) {
      events += c.events;
      rate += c.mean_rate_mevps / double(s.cameras.size());
      cams.push_back({{"name", c.name},
                      {"events", c.events},
                      {"mean_rate_mevps", c.mean_rate_mevps},
                      {"file", c.file}});
    }
    j["recordings"].push_back({{"dir", dir.string()},
                               {"rally", cfg.rally_index},
                               {"duration_s", s.duration_s},
                               {"shots", s.shots},
                               {"max_shot_speed_mps", s.max_speed_mps},
                               {"max_spin_rps", s.max_spin_rps},
                               {"cameras", cams},
                               {"wall_s", s.wall_s}});
    table.row({dir.filename().string(), fmt::format("{:.2f}", s.duration_s),
               std::to_string(s.shots), fmt::format("{:.1f}", s.max_speed_mps),
               fmt::format("{:.2f}", double(events) * 1e-6), fmt::format("{:.2f}", rate),
               fmt::format("{:.1f}", s.wall_s)});
  }
  bar.finish();
  cleanup.armed = false;
  if (a.json) {
    emitJson(j);
  } else {
    std::cout << table.str();
  }
}

}  // namespace

void addSimulateCommand(CLI::App& app) {
  auto a = std::make_shared<SimulateArgs>();
  auto* c = app.add_subcommand(
      "simulate", "Simulate recordings of the lab: event cameras (EVT 3.0 / HDF5) and exact truth");
  c->add_option("--lab", a->lab, "Lab: A (4 event cameras) or B (3)")->capture_default_str();
  c->add_option("--rig", a->rig, "Rig file instead of the lab's configs/lab_*.yaml");
  c->add_option("--preset", a->preset,
                "Rally preset: elite, amateur, robot, launcher (a ball launcher) or a YAML file")
      ->capture_default_str();
  c->add_option("--physics", a->physics, "Physics YAML (default: calibrated constants)");
  c->add_option("--out", a->out, "Output folder (one sub-folder per rally)")->required();
  c->add_option("--rallies", a->rallies, "Number of rallies")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  addWholeNumberOption(c, "--first", a->first,
                       "Index of the first rally (shards: disjoint ranges)");
  addWholeNumberOption(c, "--seed", a->seed, "Data set seed");
  c->add_option("--jobs", a->jobs, "Threads (the cameras of a recording share them)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  c->add_option("--cameras", a->cameras, "Only these event cameras (names)");
  c->add_option("--events", a->events,
                "Event files: evt3 (RAW; also 'raw', encoded as --raw-version says), hdf5 or both")
      ->capture_default_str();
  c->add_option("--raw-version", a->raw_version,
                "Encoding of the RAW files: evt3 (an EVK4's default), evt2, evt21 or "
                "evt21-legacy (EVT 2.1 with the IMX636's swapped halves)")
      ->check(CLI::IsMember({"evt3", "evt2", "evt21", "evt21-legacy"}))
      ->capture_default_str();
  c->add_option("--max-duration", a->max_duration_s,
                "Cut each rally after this many seconds (0: the whole rally)")
      ->check(nonNegative());
  c->add_flag("--frames", a->frames,
              "Also simulate the frame cameras (Bayer frames at the 200 Hz trigger; slow)");
  c->add_option("--frame-cameras", a->frame_cameras,
                "Only these frame cameras (names; implies --frames)");
  c->add_flag("--no-randomise", a->no_randomise, "Use the nominal sensor parameters everywhere");
  addFactorOption(c, "--light-scale", a->light_scale,
                  "Scale the lab's light by this factor, or by one drawn per rally in LOW HIGH "
                  "(training data: lighting randomised)",
                  4.0);
  addFactorOption(c, "--ball-brightness", a->ball_brightness,
                  "Scale the ball's colour by this factor, or by one drawn per rally in LOW HIGH "
                  "(training data: the ball's contrast randomised)",
                  1.5);
  c->add_flag("--randomise-look", a->randomise_look,
              "Draw the table, floor and wall colours per rally (training data)");
  c->add_flag("--randomise-light", a->randomise_light,
              "Draw the main light's direction and the ambient share per rally (training data)");
  c->add_option("--light-dir", a->light_dir,
                "The main light's direction instead of the lab's: X Y Z towards the light, world "
                "frame, Z > 0")
      ->expected(3);
  c->add_option("--ambient", a->ambient,
                "The ambient share of the light instead of the lab's (0 to 1; lab A 0.6, B 0.5)")
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--sensor-ranges", a->sensor_ranges,
                "YAML file of [low, high] ranges the event cameras' parameters are drawn from "
                "(keys of sim::parseEventSensorRanges; keys left out keep the lab's ranges)");
  c->add_flag("--no-slow-tiles", a->no_slow_tiles,
              "Render every tile that something moving touches at every step, also those that "
              "only slowly moving things touch (slower; the recordings made before slow tiles)");
  c->add_flag("--legacy-racket-handover", a->legacy_racket_handover,
              "Between two close hits, let a player's racket jump from its recovery to the next "
              "preparation, as the animation of the recordings made before 2026-12-18 did");
  c->add_flag("--json", a->json, "Print the summary as JSON");
  c->add_flag("--quiet", a->quiet, "No progress bar");
  c->callback([a] { run(*a); });
}

}  // namespace rallies::cli
