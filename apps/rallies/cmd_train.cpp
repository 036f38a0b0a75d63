// rallies train, rallies model average, rallies model info: training the learned detector, and
// its model files.
#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/eval/sim_crops.hpp"
#include "rallies/io/event_crops.hpp"
#include "rallies/io/zip_check.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/event_sensor.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {
namespace fs = std::filesystem;

namespace {

detect::LabelSource parseLabels(const std::string& s) {
  if (s == "pipeline") return detect::LabelSource::Pipeline;
  if (s == "truth") return detect::LabelSource::Truth;
  throw UsageError("--labels must be pipeline or truth, got '" + s + "'");
}

// rallies model info: the archive check, the description each model carries, and the training
// report (M.pt.json) where one lies beside it. Every file is described; a damaged one gets its
// error in its row, and the command fails at the end.
void runModelInfo(const std::vector<fs::path>& models, bool as_json) {
  nlohmann::json out = nlohmann::json::array();
  Table t({"model", "size (kB)", "entries", "width", "parameters", "input", "anchor radii (px)",
           "steps (report)", "wall (s, report)"});
  std::size_t bad = 0;
  // The step of the last checkpoint a training wrote beside `file` (M.pt.state), if any.
  const auto checkpointStep = [](const fs::path& file) -> std::optional<long long> {
    std::ifstream in(file.string() + ".state");
    std::string key;
    long long step = -1;
    if (in >> key >> step && key == "step" && step >= 0) return step;
    return std::nullopt;
  };
  for (const fs::path& file : models) {
    // A training under way before its first checkpoint: its report is there, its model not yet.
    if (!fs::exists(file)) {
      const fs::path report_file = file.string() + ".json";
      nlohmann::json r;
      try {
        r = readJsonFile(report_file.string());
      } catch (const Error&) {
        r = nullptr;
      }
      if (r.is_object() && r.value("status", std::string()) == "training") {
        out.push_back({{"model", file.string()},
                       {"in_training", true},
                       {"report",
                        {{"file", report_file.string()},
                         {"command", r.value("command", std::string())},
                         {"status", "training"}}}});
        t.row({file.filename().string(), "-", "no model yet", "-", "-", "-", "-",
               "? (in training, before its first checkpoint)", "-"});
        continue;
      }
      ++bad;
      const std::string why = file.string() + ": model file not found";
      out.push_back({{"model", file.string()}, {"error", why}});
      t.row({file.filename().string(), "-", "not found", "-", "-", "-", "-", "-", "-"});
      std::cerr << "error: " << why << "\n";
      continue;
    }
    io::ZipCheck check;
    std::optional<detect::Detector> d;
    try {
      d.emplace(file);  // checks the archive's CRC-32s first
      check = d->archiveCheck();
    } catch (const Error& e) {
      ++bad;
      out.push_back({{"model", file.string()}, {"error", e.what()}});
      t.row(
          {file.filename().string(), "-", "damaged or not a model", "-", "-", "-", "-", "-", "-"});
      std::cerr << "error: " << e.what() << "\n";
      continue;
    }
    const detect::ModelConfig& c = d->config();
    // One channel: the binary occupancy of the real crops (no time decay).
    const char* decay = c.input.channels == 1                  ? "binary"
                        : c.input.decay == repr::Decay::Linear ? "linear"
                                                               : "exponential";
    nlohmann::json j = {{"model", file.string()},
                        {"bytes", fs::file_size(file)},
                        {"archive_entries", check.entries},
                        {"width", c.width},
                        {"in_channels", c.in_channels},
                        {"parameters", detect::parameterCount(c)},
                        {"strides", c.heads.strides},
                        {"radii_px", c.heads.radii_px},
                        {"velocity_scale_px_per_ms", c.heads.velocity_scale_px_per_ms},
                        {"input",
                         {{"channels", c.input.channels},
                          {"width_px", c.input.width_px},
                          {"height_px", c.input.height_px},
                          {"window_us", c.input.window_us},
                          {"decay", decay}}},
                        {"report", nullptr}};
    const fs::path report_file = file.string() + ".json";
    std::string steps = "-", wall = "-";
    if (fs::is_regular_file(report_file)) {
      // A report that cannot be read, or of another model (its name or its size differ), is
      // named as such: the model itself is fine.
      try {
        const nlohmann::json r = readJsonFile(report_file.string());
        nlohmann::json brief = {{"file", report_file.string()}};
        for (const char* key :
             {"command", "status", "steps", "seed", "wall_s", "threads", "averaged"})
          brief[key] = r.contains(key) ? r[key] : nlohmann::json(nullptr);
        // A report with the weights' fingerprint is of this model when they agree, whatever
        // its name; an older one (without) when it names the file.
        const bool fingerprinted = r.contains("weights_id") && r["weights_id"].is_string();
        const bool named =
            fingerprinted
                ? r["weights_id"].get<std::string>() == fmt::format("{:016x}", check.content_id)
                : r.contains("model") && r["model"].is_string() &&
                      fs::path(r["model"].get<std::string>()).filename() == file.filename();
        const bool sized =
            r.contains("parameters") && r["parameters"].is_number_integer() &&
            r["parameters"].get<std::int64_t>() == std::int64_t(detect::parameterCount(c));
        brief["of_this_model"] = named && sized;
        if (!(named && sized)) {
          steps = "? (report of another model)";
          std::cerr << fmt::format(
              "warning: {} does not describe {} (it names {}, {} parameters)\n",
              report_file.string(), file.string(), r.value("model", std::string("no model")),
              r.contains("parameters") ? r["parameters"].dump() : std::string("no count of"));
        } else {
          if (r.contains("steps") && r["steps"].is_number()) steps = r["steps"].dump();
          if (r.contains("averaged") && r["averaged"].is_array())
            steps = fmt::format("average of {}", r["averaged"].size());
          if (r.contains("wall_s") && r["wall_s"].is_number())
            wall = fmt::format("{:.0f}", r["wall_s"].get<double>());
          // A training under way (or killed without its end) and one stopped by a signal.
          const std::string status = r.contains("status") && r["status"].is_string()
                                         ? r["status"].get<std::string>()
                                         : std::string("finished");
          if (status == "training") {
            const auto at = checkpointStep(file);
            steps = at ? fmt::format(
                             "? (in training, checkpoint at step {}, or stopped before "
                             "writing its report)",
                             *at)
                       : "? (in training, or stopped before writing its report)";
          } else if (status == "interrupted") {
            steps += " (interrupted: --resume continues it)";
          }
        }
        j["report"] = brief;
      } catch (const Error& e) {
        std::cerr << "warning: " << e.what() << "\n";
        j["report"] = {{"file", report_file.string()}, {"error", e.what()}};
        steps = "? (unreadable report)";
      }
    }
    t.row({file.filename().string(), fmt::format("{:.0f}", double(fs::file_size(file)) / 1e3),
           fmt::format("{} (CRC-32 ok)", check.entries), fmt::format("{:g}", c.width),
           fmt::format("{}", detect::parameterCount(c)),
           fmt::format("{} ch {}x{}, {} us, {}", c.input.channels, c.input.width_px,
                       c.input.height_px, c.input.window_us, decay),
           fmt::format("s8 {:g}/{:g}, s16 {:g}/{:g}", c.heads.radii_px[0][0],
                       c.heads.radii_px[0][1], c.heads.radii_px[1][0], c.heads.radii_px[1][1]),
           steps, wall});
    out.push_back(std::move(j));
  }
  if (as_json) {
    emitJson(out);
  } else {
    std::cout << t.str();
  }
  if (bad > 0)
    throw Error(fmt::format("{} of the {} files {} not a readable model", bad, models.size(),
                            bad == 1 ? "is" : "are"));
}

// The fingerprint of a model file's contents (io::ZipCheck::content_id), as its report holds it:
// a copy under another name keeps it.
std::string weightsId(const fs::path& model) {
  return fmt::format("{:016x}", io::checkZipArchive(model).content_id);
}

std::string commandLine(int argc, const char* const* argv) {
  std::string s = "rallies";
  for (int i = 1; i < argc; ++i) s += std::string(" ") + argv[i];
  return s;
}

nlohmann::json lossJson(const detect::LossTerms& l) {
  return {{"total", l.total},
          {"objectness", l.objectness},
          {"position", l.position},
          {"radius", l.radius},
          {"velocity", l.velocity}};
}

// --interior-thinning: a thinned crop keeps its ball's interior pixels with a probability drawn
// uniformly from [0, kInteriorKeepMax].
constexpr double kInteriorKeepMax = 0.5;

struct TrainArgs {
  std::vector<std::string> data;
  std::string out;
  double width = 0.25;
  int crop = 64;
  std::int64_t steps = 4000;
  int batch = 12;
  int accumulation = 2;
  double lr = 1e-4;
  std::uint64_t seed = 1;
  int threads = 2;
  std::string labels = "pipeline";
  std::vector<std::string> cameras;
  int label_stride = 1;
  double negatives = 0.2;
  double polarity_swap = 0.0;
  double half_ball_dropout = 0.0;
  bool legacy_flip_labels = false;
  bool resume = false;
  std::string init;
  std::int64_t checkpoint_every = 250;
  int sim_crops = 0;
  std::string physics;        ///< flight model of the simulated crops (default: the calibrated one)
  std::string sensor_ranges;  ///< ranges of the simulated crops' sensor draws (YAML)
  double interior_thinning = 0;  ///< share of the simulated crops whose ball interior is thinned
  bool plain_ball = false;       ///< simulated crops of a ball without the dotted stencil
  bool overwrite = false;
  bool json = false;
  bool quiet = false;
  std::string command;
};

// The options that decide what a training computes (not where it prints or how often it saves),
// as written into its report and compared when it is resumed. `mc`: the network trained.
nlohmann::json trainOptions(const TrainArgs& a, const detect::ModelConfig& mc) {
  nlohmann::json o{{"data", a.data},
                   {"width", mc.width},
                   {"steps", a.steps},
                   {"batch", a.batch},
                   {"accumulation", a.accumulation},
                   {"lr", a.lr},
                   {"seed", a.seed},
                   {"threads", a.threads},
                   {"init", a.init}};
  if (a.sim_crops > 0) {
    o["sim_crops"] = a.sim_crops;
    o["physics"] = a.physics;
    o["sensor_ranges"] = a.sensor_ranges;
    o["interior_thinning"] = a.interior_thinning;
    o["plain_ball"] = a.plain_ball;
  } else {
    o["crop"] = a.crop;
    o["labels"] = a.labels;
    o["cameras"] = a.cameras;
    o["label_stride"] = a.label_stride;
    o["negatives"] = a.negatives;
    o["polarity_swap"] = a.polarity_swap;
    o["half_ball_dropout"] = a.half_ball_dropout;
    o["legacy_flip_labels"] = a.legacy_flip_labels;
  }
  return o;
}

// The command-line name of a trainOptions key.
std::string optionName(const std::string& key) {
  if (key == "data") return "the recordings";
  std::string name = "--" + key;
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

// The options in which a resumed run differs from the run that wrote the checkpoint (from its
// report), each {option, checkpoint, now}. A report without options (from an earlier version,
// or none at all) gives null: nothing to compare.
nlohmann::json changedOnResume(const fs::path& report_file, const nlohmann::json& now) {
  if (!fs::is_regular_file(report_file)) return nullptr;
  nlohmann::json before;
  try {
    before = readJsonFile(report_file.string());
  } catch (const Error&) {
    return nullptr;
  }
  if (!before.is_object() || !before.contains("options") || !before["options"].is_object())
    return nullptr;
  nlohmann::json changed = nlohmann::json::array();
  for (const auto& [key, value] : now.items()) {
    const nlohmann::json was = before["options"].value(key, nlohmann::json(nullptr));
    if (was != value) changed.push_back({{"option", key}, {"checkpoint", was}, {"now", value}});
  }
  for (const auto& [key, value] : before["options"].items())
    if (!now.contains(key))
      changed.push_back({{"option", key}, {"checkpoint", value}, {"now", nullptr}});
  return changed;
}

// Set by SIGINT or SIGTERM during a training: it stops after its step, with a checkpoint.
std::atomic<bool> g_stop_training{false};
extern "C" void stopTraining(int sig) {
  g_stop_training.store(true);
  std::signal(sig, SIG_DFL);  // a second one ends the program at once
}

void runTrain(const TrainArgs& a, const CLI::App& cmd) {
  const bool width_given = cmd.count("--width") > 0;
  if (a.out.empty()) throw UsageError("--out is required");
  if (std::filesystem::is_directory(a.out))
    throw UsageError("--out " + a.out + " is a folder: give the model file's name (e.g. " +
                     (std::filesystem::path(a.out) / "model.pt").string() + ")");
  const fs::path out(a.out), state_file(a.out + ".state"), optim_file(a.out + ".optim"),
      report_file(a.out + ".json");
  if (a.resume && a.overwrite)
    throw UsageError("--resume continues the model at --out; --overwrite would replace it");
  prepareOutputFile(a.out, "--out");  // its folder, for the report written at the first step
  // Nothing of someone's is replaced unasked: a model, or anything else, at --out.
  if (!a.resume && fs::exists(out) && !a.overwrite)
    throw UsageError("--out " + a.out +
                     " exists: --resume continues its training, --overwrite trains a new model "
                     "in its place; or give another name");
  detect::ModelConfig mc;
  mc.width = a.width;
  // The network is the checkpoint's when resuming, else the starting model's with --init.
  const std::string base_file = a.resume && fs::exists(out) ? a.out : a.init;
  if (!base_file.empty()) {
    const detect::Detector base{fs::path(base_file)};
    if (width_given && std::abs(a.width - base.config().width) > 1e-12)
      throw UsageError(fmt::format("--width {:g}: {} {} is a network of width {:g}", a.width,
                                   base_file == a.init ? "--init" : "the checkpoint", base_file,
                                   base.config().width));
    // Before the data are read: a model of the other representation cannot go on.
    const int channels = a.sim_crops > 0 ? 1 : 2;
    if (base.config().in_channels != channels)
      throw UsageError(fmt::format("{} {} is a model of {} input channel{}; {} needs {}",
                                   base_file == a.init ? "--init" : "the checkpoint", base_file,
                                   base.config().in_channels,
                                   base.config().in_channels == 1 ? "" : "s",
                                   a.sim_crops > 0 ? "--sim-crops (the real crops' representation)"
                                                   : "training on recordings",
                                   channels));
    mc.width = base.config().width;
    mc.heads = base.config().heads;
  }
  if (a.resume && fs::exists(out) && !fs::exists(optim_file) && fs::exists(state_file))
    std::cerr << fmt::format(
        "train: warning: {} is missing: the optimiser restarts, so the result will differ from an "
        "uninterrupted run's\n",
        optim_file.string());
  requireDistinct(a.cameras, "--cameras");
  std::unique_ptr<detect::SampleSource> source;
  nlohmann::json data;
  const auto t_load = std::chrono::steady_clock::now();
  if (a.sim_crops > 0) {
    if (!a.data.empty())
      throw UsageError("--sim-crops trains on simulated crops: it excludes recordings (" +
                       a.data.front() + ")");
    if (!a.cameras.empty()) throw UsageError("--cameras is for recordings, not --sim-crops");
    if (a.labels != "pipeline") throw UsageError("--labels is for recordings, not --sim-crops");
    if (a.polarity_swap > 0.0)
      throw UsageError("--polarity-swap needs the 2-channel surface; --sim-crops has one channel");
    if (a.half_ball_dropout > 0.0)
      throw UsageError(
          "--half-ball-dropout is for recordings' windows; --sim-crops renders its own");
    if (a.legacy_flip_labels)
      throw UsageError(
          "--legacy-flip-labels is for recording labels; the simulated crops' labels are in the "
          "index convention already");
    for (const char* opt : {"--crop", "--negatives", "--label-stride"})
      if (cmd.count(opt) > 0)
        throw UsageError(std::string(opt) +
                         " is for recordings; --sim-crops trains on whole 64 x 64 crops of a "
                         "ball");
    // The real crops' representation: 1 ms binary occupancy, 64 x 64, one channel.
    mc.in_channels = 1;
    mc.input.channels = 1;
    mc.input.width_px = mc.input.height_px = io::kCropSizePx;
    mc.input.window_us = 1000;
    eval::SimCropOptions o = eval::realCropsCalibration();
    if (!a.physics.empty()) o.flight = physics::loadEnvironment(a.physics).flight;
    o.samples = a.sim_crops;
    o.seed = a.seed;
    o.randomise_sensor = true;
    if (a.plain_ball) o.look.ball_dots = false;
    if (!a.sensor_ranges.empty())
      o.ranges = sim::parseEventSensorRanges(config::Node::loadFile(a.sensor_ranges), o.ranges);
    if (!a.quiet)
      std::cerr << fmt::format("train: simulating {} crops (seed {})\n", o.samples, o.seed);
    std::vector<detect::ImageSamples::Item> items;
    // Its own generator, drawn from only with --interior-thinning, so that trainings without it
    // are unchanged.
    std::mt19937_64 thin_rng(a.seed ^ 0x7468696e6e696e67ULL);
    std::size_t thinned = 0, with_contacts = 0;
    for (int i = 0; i < o.samples; ++i) {
      const eval::SimCrop c = eval::simulateCrop(o, std::uint64_t(i));
      io::EventCrop crop = c.crop;
      if (c.contacts > 0) ++with_contacts;
      if (a.interior_thinning > 0.0 &&
          std::uniform_real_distribution<double>(0.0, 1.0)(thin_rng) < a.interior_thinning) {
        const double keep = std::uniform_real_distribution<double>(0.0, kInteriorKeepMax)(thin_rng);
        crop = eval::thinBallInterior(c, o, keep, thin_rng);
        ++thinned;
      }
      detect::ImageSamples::Item it;
      it.input.assign(mc.input.size(), 0.0F);
      for (int y = 0; y < io::kCropSizePx; ++y)
        for (int x = 0; x < io::kCropSizePx; ++x)
          if (crop.at(x, y)) it.input[std::size_t(y * io::kCropSizePx + x)] = 1.0F;
      it.ball = {c.crop.centre_px.x(),           c.crop.centre_px.y(),           c.radius_px,
                 c.image_velocity_px_per_ms.x(), c.image_velocity_px_per_ms.y(), true};
      items.push_back(std::move(it));
    }
    data = {{"kind", "simulated real-crop representation"},
            {"crops", o.samples},
            {"seed", o.seed},
            {"calibration", "eval::realCropsCalibration, sensor randomised per crop"},
            {"sensor_ranges",
             a.sensor_ranges.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.sensor_ranges)},
            {"plain_ball", a.plain_ball},
            {"interior_thinning", a.interior_thinning},
            {"interior_keep_max", kInteriorKeepMax},
            {"thinned_crops", thinned},
            {"crops_with_contacts", with_contacts},
            {"physics", a.physics.empty() ? std::string("defaults") : a.physics}};
    detect::Augmentation aug;
    aug.p_flip_x = aug.p_flip_y = 0.5;
    source = std::make_unique<detect::ImageSamples>(mc.input, std::move(items), 10, aug);
  } else {
    if (a.plain_ball) throw UsageError("--plain-ball is for --sim-crops");
    if (!a.physics.empty())
      throw UsageError(
          "--physics is for --sim-crops; recordings were simulated with their own physics");
    if (a.interior_thinning > 0.0)
      throw UsageError(
          "--interior-thinning is for --sim-crops (the simulated real-crop representation)");
    if (!a.sensor_ranges.empty())
      throw UsageError(
          "--sensor-ranges is for --sim-crops; recordings were simulated with their own "
          "sensor draws");
    if (a.data.empty())
      throw UsageError("train: give recordings or data-set folders (or --sim-crops N, N > 0)");
    if (a.crop <= 0 || a.crop % 16 != 0)
      throw UsageError("--crop must be a positive multiple of 16, got " + std::to_string(a.crop));
    mc.input.width_px = mc.input.height_px = a.crop;
    const auto recs = expandRecordings(a.data);
    std::vector<detect::CameraData> cams;
    for (const auto& r : recs) {
      const sim::RecordingInfo info = sim::readRecordingInfo(r, sim::FrameFiles::Optional);
      auto c = detect::loadRecordingCameras(r, parseLabels(a.labels), a.cameras);
      nlohmann::json cj = nlohmann::json::array();
      for (const auto& cam : c) cj.push_back(cam.camera);
      data["recordings"].push_back(
          {{"path", r.string()},
           {"lab", info.lab},
           {"preset", info.preset.empty() ? nlohmann::json(nullptr) : nlohmann::json(info.preset)},
           {"seed", info.has_seed ? nlohmann::json(info.seed) : nlohmann::json(nullptr)},
           {"rally", info.has_seed ? nlohmann::json(info.rally_index) : nlohmann::json(nullptr)},
           {"cameras", cj}});
      for (auto& cam : c) {
        if (a.crop > cam.width_px || a.crop > cam.height_px)
          throw Error(fmt::format("--crop {} is larger than camera {}'s {}x{} sensor in {}", a.crop,
                                  cam.camera, cam.width_px, cam.height_px, r.string()));
        cams.push_back(std::move(cam));
      }
      if (!a.quiet) std::cerr << "train: loaded " << r.string() << "\n";
    }
    detect::RecordingSampleConfig rc;
    rc.spec = mc.input;
    rc.labels = parseLabels(a.labels);
    rc.label_stride = a.label_stride;
    rc.p_negative = a.negatives;
    rc.augmentation.p_swap_polarity = a.polarity_swap;
    rc.augmentation.p_drop_half = a.half_ball_dropout;
    if (a.legacy_flip_labels) rc.label_pixels = detect::PixelConvention::Index;
    auto rs = std::make_unique<detect::RecordingSamples>(std::move(cams), rc);
    data["labels"] = a.labels;
    data["label_stride"] = a.label_stride;
    data["negative_share"] = a.negatives;
    data["polarity_swap"] = a.polarity_swap;
    data["half_ball_dropout"] = a.half_ball_dropout;
    data["augmentation_label_pixels"] = a.legacy_flip_labels ? "index (legacy)" : "projected";
    data["positive_windows"] = rs->positives();
    data["absent_windows"] = rs->absent();
    if (!a.quiet)
      std::cerr << fmt::format("train: {} windows with a visible ball, {} without\n",
                               rs->positives(), rs->absent());
    source = std::move(rs);
  }
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
  detect::TrainConfig tc;
  tc.stop = &g_stop_training;
  tc.steps = a.steps;
  tc.batch = a.batch;
  tc.accumulation = a.accumulation;
  tc.lr = a.lr;
  tc.seed = a.seed;
  tc.threads = a.threads;
  tc.checkpoint = a.out;
  tc.checkpoint_every = a.checkpoint_every;
  tc.resume = a.resume;
  // Curriculum over the run: radius weight rises over the first half, velocity enters after a
  // tenth and reaches full weight at three quarters.
  tc.w_radius = {0.5, 2.0, 0, a.steps / 2};
  tc.w_velocity = {0.0, 2.0, a.steps / 10, a.steps * 3 / 4};
  if (!a.init.empty()) {
    // Fine-tuning a trained model: every term at its full weight from the first step.
    tc.init = a.init;
    tc.w_radius = {2.0, 2.0, 0, 0};
    tc.w_velocity = {2.0, 2.0, 0, 0};
  }
  const nlohmann::json options = trainOptions(a, mc);
  const nlohmann::json changed =
      a.resume ? changedOnResume(report_file, options) : nlohmann::json(nullptr);
  if (a.resume && fs::exists(out)) {
    if (changed.is_null()) {
      std::cerr << fmt::format(
          "train: note: {} does not list the options of the run that wrote the checkpoint: "
          "they cannot be compared with these\n",
          report_file.string());
    } else {
      for (const auto& c : changed)
        std::cerr << fmt::format("train: note: resumed with {} {} (the checkpoint's run: {})\n",
                                 optionName(c["option"].get<std::string>()), c["now"].dump(),
                                 c["checkpoint"].dump());
    }
  }
  if (!a.resume) {
    // A new training: the former model's checkpoint state would resume the wrong run.
    fs::remove(state_file);
    fs::remove(optim_file);
  }
  // From its first step until its end the report says a training is under way (model info
  // reads it); before that step an error leaves the former report as it was.
  nlohmann::json j{{"command", a.command},
                   {"model", a.out},
                   {"status", "training"},
                   {"options", options},
                   {"changed_on_resume", changed},
                   {"width", mc.width},
                   {"parameters", detect::parameterCount(mc)}};
  detect::Detector model(mc, a.seed);
  // The bar counts this run's steps (a resumed run starts at its checkpoint's step).
  std::unique_ptr<Progress> bar;
  std::int64_t first = 0;
  // Ctrl-C (or a SIGTERM) stops after the step in progress, with a checkpoint to resume from.
  g_stop_training.store(false);
  struct Handlers {
    void (*int_handler)(int) = std::signal(SIGINT, stopTraining);
    void (*term_handler)(int) = std::signal(SIGTERM, stopTraining);
    ~Handlers() {
      std::signal(SIGINT, int_handler == SIG_ERR ? SIG_DFL : int_handler);
      std::signal(SIGTERM, term_handler == SIG_ERR ? SIG_DFL : term_handler);
    }
  };
  std::optional<Handlers> handlers(std::in_place);
  const auto res = detect::train(model, *source, tc, [&](const detect::TrainProgress& p) {
    if (!bar) {
      emitJson(j, report_file.string());
      first = p.step - 1;
      bar = std::make_unique<Progress>("train", double(p.steps - first), !a.quiet && !a.json);
    }
    bar->update(double(p.step - first),
                fmt::format("step {}/{} loss {:.3f} (obj {:.3f} pos {:.3f} r {:.3f} v {:.3f}; "
                            "mean over up to 50 steps)",
                            p.step, p.steps, p.loss.total, p.loss.objectness, p.loss.position,
                            p.loss.radius, p.loss.velocity));
  });
  handlers.reset();
  if (bar) res.interrupted ? bar->stop() : bar->finish();
  if (res.steps == res.first_step) {
    // A resumed training already at its end: the model and its report stay as they are (the
    // report of the run that finished it).
    if (a.json) {
      emitJson(readJsonFile(report_file.string()));
      return;
    }
    std::cout << fmt::format("{} is already trained to step {}: nothing to do ({}.json kept)\n",
                             a.out, res.steps, a.out);
    return;
  }
  j = {{"command", a.command},
       {"model", a.out},
       {"status", res.interrupted ? "interrupted" : "finished"},
       {"options", options},
       {"changed_on_resume", changed},
       {"width", mc.width},
       {"input",
        {{"channels", mc.input.channels},
         {"width_px", mc.input.width_px},
         {"height_px", mc.input.height_px},
         {"window_us", mc.input.window_us}}},
       {"parameters", detect::parameterCount(mc)},
       {"data", data},
       {"init", a.init.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.init)},
       {"data_load_s", load_s},
       {"steps", res.steps},
       {"first_step", res.first_step},
       {"batch", tc.batch},
       {"accumulation", tc.accumulation},
       {"lr", tc.lr},
       {"seed", tc.seed},
       {"threads", tc.threads},
       {"hardware_threads", std::thread::hardware_concurrency()},
       {"wall_s", res.wall_s},
       {"loss_steps", res.loss_steps},
       {"first_loss", lossJson(res.first_loss)},
       {"last_loss", lossJson(res.last_loss)},
       {"weights_id", weightsId(out)}};
  emitJson(j, report_file.string());
  if (res.interrupted)
    throw Error(fmt::format(
        "training interrupted at step {} of {}: {} holds that step's checkpoint (its report "
        "says so); the same command with --resume{} continues it",
        res.steps, a.steps, a.out, a.overwrite ? " instead of --overwrite" : ""));
  if (a.json) {
    emitJson(j);
    return;
  }
  const std::int64_t done = res.steps - res.first_step;
  std::cout << fmt::format(
      "trained {} step{} ({} to {}) in {}: loss {:.3f} -> {:.3f} (means over the first and the "
      "last {} step{})\nmodel: {} ({} parameters), report: {}.json\n",
      done, done == 1 ? "" : "s", res.first_step, res.steps,
      res.wall_s < 10 ? fmt::format("{:.1f} s", res.wall_s) : fmt::format("{:.0f} s", res.wall_s),
      res.first_loss.total, res.last_loss.total, res.loss_steps, res.loss_steps == 1 ? "" : "s",
      a.out, detect::parameterCount(mc), a.out);
}

}  // namespace

void addTrainCommands(CLI::App& app, int argc, const char* const* argv) {
  auto ta = std::make_shared<TrainArgs>();
  ta->command = commandLine(argc, argv);
  auto* tr = app.add_subcommand("train", "Train the ball detector (LibTorch, CPU)");
  tr->add_option("data", ta->data, "Recordings or data-set folders (labelled: rallies label)");
  tr->add_option("--out", ta->out,
                 "Model file to write; its checkpoints are OUT (the weights), OUT.state and "
                 "OUT.optim, its report OUT.json")
      ->required();
  tr->add_option("--width", ta->width,
                 "Width multiplier (1: the paper's network; with --init or --resume the model's)")
      ->check(CLI::Range(0.05, 2.0))
      ->capture_default_str();
  tr->add_option("--crop", ta->crop, "Training crop size (px, multiple of 16)")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  tr->add_option("--steps", ta->steps, "Optimiser steps")
      ->check(CLI::Range(1, 100000000))
      ->capture_default_str();
  tr->add_option("--batch", ta->batch, "Batch size")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  tr->add_option("--accumulation", ta->accumulation, "Batches per optimiser step")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  tr->add_option("--lr", ta->lr, "AdamW learning rate")
      ->check(CLI::Range(1e-7, 1.0))
      ->capture_default_str();
  addWholeNumberOption(tr, "--seed", ta->seed, "Seed (weights, samples)");
  tr->add_option("--threads", ta->threads, "LibTorch threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  tr->add_option("--labels", ta->labels,
                 "Labels to learn: pipeline (labels.h5, the default) or truth (truth.h5)")
      ->capture_default_str();
  tr->add_option("--cameras", ta->cameras, "Only these event cameras");
  tr->add_option("--label-stride", ta->label_stride, "Use every n-th 1 kHz label")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  tr->add_option("--negatives", ta->negatives,
                 "Share of negative crops (centred on events away from the ball)")
      ->check(CLI::Range(0.0, 0.8))
      ->capture_default_str();
  tr->add_option("--polarity-swap", ta->polarity_swap,
                 "Probability of exchanging a crop's OFF and ON channels (augmentation)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  tr->add_option("--half-ball-dropout", ta->half_ball_dropout,
                 "Probability of removing the ball's events on one side of a line through it "
                 "from a crop (augmentation: a shaded half that gives no events)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  tr->add_flag("--legacy-flip-labels", ta->legacy_flip_labels,
               "Mirror and zoom the labels of flipped and zoomed crops as the shipped surface "
               "model was trained (about (W - 1) / 2: 1 px off along a mirrored axis)");
  tr->add_flag("--resume", ta->resume,
               "Continue from the checkpoint at --out (the model, OUT.state and OUT.optim; its "
               "network's width is the checkpoint's); options that differ from the checkpoint's "
               "run are named");
  tr->add_flag("--overwrite", ta->overwrite,
               "Train a new model at --out although a file is there (default: refuse)");
  tr->add_option("--init", ta->init,
                 "Fine-tune: start from this model's weights and network (its width), with a "
                 "fresh optimiser and every loss term at full weight (with --resume: the "
                 "fine-tune's schedule, from its checkpoint)")
      ->check(CLI::ExistingFile);
  tr->add_option("--checkpoint-every", ta->checkpoint_every,
                 "Steps between checkpoints (0: only at the end)")
      ->check(CLI::Range(0, 100000000))
      ->capture_default_str();
  tr->add_option("--sim-crops", ta->sim_crops,
                 "Train on this many simulated crops of the real crops' representation (1 ms "
                 "binary occupancy, 64 x 64) instead of recordings")
      ->check(CLI::Range(0, 10000000));
  tr->add_option("--physics", ta->physics,
                 "Physics YAML of the simulated crops' flights (--sim-crops; default: the "
                 "calibrated constants)")
      ->check(CLI::ExistingFile);
  tr->add_flag("--plain-ball", ta->plain_ball,
               "Simulated crops (--sim-crops) of a plain ball, without the dotted ball's stencil "
               "(the real set's ball carries none)");
  tr->add_option("--interior-thinning", ta->interior_thinning,
                 "Share of the simulated crops (--sim-crops) whose ball interior is thinned: "
                 "pixels 2 px inside the outline kept with a probability drawn from [0, 0.5] "
                 "(augmentation: the real crops' quieter ball interior; docs/detector.md)")
      ->check(CLI::Range(0.0, 1.0));
  tr->add_option("--sensor-ranges", ta->sensor_ranges,
                 "YAML file of [low, high] ranges the simulated crops' sensors are drawn from "
                 "(--sim-crops; keys of sim::parseEventSensorRanges; keys left out keep "
                 "eval::realCropsCalibration's ranges)")
      ->check(CLI::ExistingFile);
  tr->add_flag("--json", ta->json, "Print the training report as JSON");
  tr->add_flag("--quiet", ta->quiet, "No progress output");
  tr->callback([ta, tr] { runTrain(*ta, *tr); });

  struct AverageArgs {
    std::vector<fs::path> models;
    fs::path out;
    bool overwrite = false;
  };
  auto aa = std::make_shared<AverageArgs>();
  auto* model_cmd = app.add_subcommand("model", "Detector model files");
  model_cmd->require_subcommand(1);
  auto* avg = model_cmd->add_subcommand(
      "average", "Average the weights of models of one training (e.g. its last stages)");
  avg->add_option("models", aa->models, "Model files (the same network and input)")
      ->required()
      ->check(CLI::ExistingFile);
  avg->add_option("--out", aa->out, "Model file to write")->required();
  avg->add_flag("--overwrite", aa->overwrite,
                "Replace the file at --out if there is one (default: refuse)");
  avg->callback([aa, command = ta->command] {
    if (fs::is_directory(aa->out))
      throw UsageError("--out " + aa->out.string() + " is a folder: give the model file's name");
    prepareOutputFile(aa->out.string(), "--out");  // a name ending in '/'; a missing folder
    if (fs::exists(aa->out) && !aa->overwrite)
      throw UsageError("--out " + aa->out.string() +
                       " exists: --overwrite replaces it, or give another name");
    for (std::size_t i = 0; i < aa->models.size(); ++i)
      for (std::size_t k = 0; k < i; ++k)
        if (fs::weakly_canonical(aa->models[i]) == fs::weakly_canonical(aa->models[k])) {
          std::cerr << fmt::format(
              "model average: warning: {} is given more than once and counts as often\n",
              aa->models[i].string());
          break;
        }
    const detect::Detector m = detect::Detector::average(aa->models);
    m.save(aa->out);
    // A training's checkpoint state beside the file is of the model it replaced: a --resume
    // would go on from the average with another run's optimiser.
    fs::remove(aa->out.string() + ".state");
    fs::remove(aa->out.string() + ".optim");
    // Its report: what it averages (a report of an earlier model of that name would describe
    // another model).
    nlohmann::json r{{"command", command},
                     {"model", aa->out.string()},
                     {"parameters", detect::parameterCount(m.config())},
                     {"averaged", nlohmann::json::array()},
                     {"weights_id", weightsId(aa->out)}};
    for (const auto& f : aa->models) r["averaged"].push_back(f.string());
    emitJson(r, aa->out.string() + ".json");
    std::cerr << fmt::format("model average: {} model{} -> {} (report {}.json)\n",
                             aa->models.size(), aa->models.size() == 1 ? "" : "s", aa->out.string(),
                             aa->out.string());
  });

  struct InfoArgs {
    std::vector<fs::path> models;
    bool json = false;
  };
  auto ia = std::make_shared<InfoArgs>();
  auto* info = model_cmd->add_subcommand(
      "info",
      "Check model files (every archive entry against its CRC-32) and describe them: "
      "network, input representation, anchors, and the training report beside them");
  // A model of a training before its first checkpoint is not there yet, its report is.
  info->add_option("models", ia->models,
                   "Model files (or a training's, before its first checkpoint)")
      ->required()
      ->check(CLI::Validator(
          [](const std::string& f) {
            return fs::is_regular_file(f) || fs::is_regular_file(f + ".json")
                       ? std::string()
                       : "File does not exist: " + f;
          },
          "FILE"));
  info->add_flag("--json", ia->json, "Print the descriptions as JSON");
  info->callback([ia] { runModelInfo(ia->models, ia->json); });
}

}  // namespace rallies::cli
