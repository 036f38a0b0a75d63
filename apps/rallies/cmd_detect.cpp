// rallies train / detect / eval detector / eval real-crops / bench detect: the learned detector.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <thread>

#include "commands.hpp"
#include "model_loading.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/detect/stream.hpp"
#include "rallies/eval/baselines_eval.hpp"
#include "rallies/eval/crop_figure.hpp"
#include "rallies/eval/detector_eval.hpp"
#include "rallies/eval/detector_tracking.hpp"
#include "rallies/eval/sim_crops.hpp"
#include "rallies/io/event_crops.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/repr/event_window.hpp"
#include "rallies/sim/event_sensor.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {
namespace fs = std::filesystem;

namespace {

detect::LabelSource parseLabels(const std::string& s) {
  if (s == "pipeline") return detect::LabelSource::Pipeline;
  if (s == "truth") return detect::LabelSource::Truth;
  throw Error("--labels must be pipeline or truth, got '" + s + "'");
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

// ------------------------------------------------------------------------------------------
// train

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
  bool json = false;
  bool quiet = false;
  std::string command;
};

void runTrain(const TrainArgs& a) {
  if (a.out.empty()) throw Error("--out is required");
  detect::ModelConfig mc;
  mc.width = a.width;
  if (!a.init.empty()) {
    if (a.resume)
      throw Error("--init and --resume exclude each other (a resumed run has its own weights)");
    // The network is the starting model's.
    const detect::Detector base{fs::path(a.init)};
    mc.width = base.config().width;
    mc.heads = base.config().heads;
  }
  std::unique_ptr<detect::SampleSource> source;
  nlohmann::json data;
  const auto t_load = std::chrono::steady_clock::now();
  if (a.sim_crops > 0) {
    if (a.polarity_swap > 0.0)
      throw Error("--polarity-swap needs the 2-channel surface; --sim-crops has one channel");
    if (a.half_ball_dropout > 0.0)
      throw Error("--half-ball-dropout is for recordings' windows; --sim-crops renders its own");
    if (a.legacy_flip_labels)
      throw Error(
          "--legacy-flip-labels is for recording labels; the simulated crops' labels are in the "
          "index convention already");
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
    std::size_t thinned = 0;
    for (int i = 0; i < o.samples; ++i) {
      const eval::SimCrop c = eval::simulateCrop(o, std::uint64_t(i));
      io::EventCrop crop = c.crop;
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
            {"physics", a.physics.empty() ? std::string("defaults") : a.physics}};
    detect::Augmentation aug;
    aug.p_flip_x = aug.p_flip_y = 0.5;
    source = std::make_unique<detect::ImageSamples>(mc.input, std::move(items), 10, aug);
  } else {
    if (a.plain_ball) throw Error("--plain-ball is for --sim-crops");
    if (a.interior_thinning > 0.0)
      throw Error(
          "--interior-thinning is for --sim-crops (the simulated real-crop representation)");
    if (!a.sensor_ranges.empty())
      throw Error(
          "--sensor-ranges is for --sim-crops; recordings were simulated with their own "
          "sensor draws");
    if (a.data.empty()) throw Error("train: give recordings or data-set folders (or --sim-crops)");
    if (a.crop <= 0 || a.crop % 16 != 0)
      throw Error("--crop must be a positive multiple of 16, got " + std::to_string(a.crop));
    mc.input.width_px = mc.input.height_px = a.crop;
    const auto recs = expandRecordings(a.data);
    std::vector<detect::CameraData> cams;
    for (const auto& r : recs) {
      const sim::RecordingInfo info = sim::readRecordingInfo(r, sim::FrameFiles::Optional);
      auto c = detect::loadRecordingCameras(r, parseLabels(a.labels), a.cameras);
      nlohmann::json cj = nlohmann::json::array();
      for (const auto& cam : c) cj.push_back(cam.camera);
      data["recordings"].push_back({{"path", r.string()},
                                    {"lab", info.lab},
                                    {"preset", info.preset},
                                    {"seed", info.seed},
                                    {"rally", info.rally_index},
                                    {"cameras", cj}});
      for (auto& cam : c) cams.push_back(std::move(cam));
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
    data["negative_share"] = a.negatives;
    if (a.polarity_swap > 0.0) data["polarity_swap"] = a.polarity_swap;
    if (a.half_ball_dropout > 0.0) data["half_ball_dropout"] = a.half_ball_dropout;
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
  detect::Detector model(mc, a.seed);
  // The bar counts this run's steps (a resumed run starts at its checkpoint's step).
  std::unique_ptr<Progress> bar;
  std::int64_t first = 0;
  const auto res = detect::train(model, *source, tc, [&](const detect::TrainProgress& p) {
    if (!bar) {
      first = p.step - 1;
      bar = std::make_unique<Progress>("train", double(p.steps - first), !a.quiet && !a.json);
    }
    bar->update(double(p.step - first),
                fmt::format("step {} of {}, loss {:.3f} (obj {:.3f} pos {:.3f} r {:.3f} v {:.3f})",
                            p.step, p.steps, p.loss.total, p.loss.objectness, p.loss.position,
                            p.loss.radius, p.loss.velocity));
  });
  if (bar) bar->finish();
  nlohmann::json j{{"command", a.command},
                   {"model", a.out},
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
                   {"first_loss", lossJson(res.first_loss)},
                   {"last_loss", lossJson(res.last_loss)}};
  std::ofstream(a.out + ".json") << j.dump(2) << "\n";
  if (a.json) {
    emitJson(j);
    return;
  }
  std::cout << fmt::format(
      "trained {} steps ({} to {}) in {:.0f} s: loss {:.3f} -> {:.3f}\nmodel: {} ({} "
      "parameters), report: {}.json\n",
      res.steps - res.first_step, res.first_step, res.steps, res.wall_s, res.first_loss.total,
      res.last_loss.total, a.out, detect::parameterCount(mc), a.out);
}

// ------------------------------------------------------------------------------------------
// detect

struct DetectArgs {
  bool flip_average = false;
  std::string recording;  // a recording folder or one event file
  std::string model;
  std::string camera;
  std::string geometry;  // WxH, for event files whose header does not give it
  bool skip_invalid = false;
  TimeUs period_us = 2500;
  int crop = 0;  // 0: full frame
  double threshold = 0.1;
  int threads = 2;
  std::string backend = "opencv";
  double start_s = -1, duration_s = -1;
  bool json = false;
  bool quiet = false;
};

// The events `rallies detect` runs on: one camera of a recording folder (its rig gives the
// sensor's size), or a bare event file as a camera records it (RAW EVT 2.0/2.1/3.0, DAT, HDF5;
// its header gives the size, or --geometry). The file is read chunk by chunk as the windows run.
struct DetectInput {
  std::string camera;
  int width_px = 0, height_px = 0;
  std::unique_ptr<io::EventReader> reader;
};

DetectInput openDetectInput(const DetectArgs& a) {
  DetectInput in;
  fs::path file = a.recording;
  io::ReadOptions ro;
  ro.skip_invalid = a.skip_invalid;
  if (fs::is_directory(a.recording)) {
    if (a.camera.empty())
      throw Error(a.recording + ": a recording folder needs --camera (one of its event cameras)");
    if (!a.geometry.empty())
      throw Error("--geometry is for a bare event file; a recording's rig gives the sensor's size");
    const sim::RecordingInfo info = sim::readRecordingInfo(a.recording, sim::FrameFiles::Optional);
    file = sim::eventFile(info, a.camera);
    const CameraModel& cam = info.rig.camera(a.camera);
    in.width_px = cam.width_px;
    in.height_px = cam.height_px;
    in.camera = a.camera;
  } else {
    if (!a.geometry.empty()) {
      const SensorGeometry g = io::parseGeometry(a.geometry);
      if (!g.valid())
        throw Error("--geometry: expected WxH, e.g. 1280x720, got '" + a.geometry + "'");
      ro.geometry = g;
    }
    in.camera = a.camera.empty() ? file.stem().string() : a.camera;
  }
  in.reader = io::openEventFile(file, ro);
  if (in.width_px == 0) {
    in.width_px = in.reader->info().geometry.width_px;
    in.height_px = in.reader->info().geometry.height_px;
  }
  return in;
}

void runDetect(const DetectArgs& a) {
  detect::Detector model = loadModel(a.model, a.backend, a.threads, a.flip_average);
  const DetectInput cam = openDetectInput(a);
  io::EventReader& reader = *cam.reader;
  detect::StreamOptions so;
  so.period_us = a.period_us;
  so.crop_px = a.crop;
  so.threshold = a.threshold;
  if (a.start_s >= 0) so.start_us = TimeUs(std::llround(a.start_s * 1e6));
  if (a.duration_s >= 0) so.duration_us = TimeUs(std::llround(a.duration_s * 1e6));
  detect::StreamDetector sd(model, cam.width_px, cam.height_px, so);
  Progress bar("detect", 1.0, !a.quiet && !a.json);
  io::EventChunk chunk;
  // Read until the file ends or every window asked for has run.
  while (!sd.done() && reader.next(chunk)) {
    sd.accept(chunk.events);
    const TimeUs t0 = sd.firstWindowEnd(), t1 = sd.lastWindowEnd();
    bar.update(t1 > t0 && t0 >= 0
                   ? std::clamp(double(sd.nextWindowEnd() - t0) / double(t1 - t0), 0.0, 1.0)
                   : reader.fractionRead());
  }
  const std::string where = reader.info().path.string();
  if (sd.firstWindowEnd() < 0) throw Error(where + ": camera " + cam.camera + " has no events");
  sd.finish();
  bar.finish();
  const io::DecodeStats& stats = reader.stats();
  if (stats.skipped() > 0)
    std::cerr << fmt::format("note: {} invalid words, events or bytes skipped; the first: {}\n",
                             stats.skipped(), stats.first_issue);
  const detect::StreamResult& r = sd.result();
  const std::vector<detect::Detection>& found = r.detections;
  const std::size_t windows = r.windows, full = r.full_frame_windows;
  const double infer_s = r.inference_s;
  nlohmann::json j{{"recording", a.recording},
                   {"camera", cam.camera},
                   {"format", io::formatName(reader.info().format)},
                   {"sensor", {cam.width_px, cam.height_px}},
                   {"events_read", stats.events},
                   {"skipped_invalid", stats.skipped()},
                   {"model", a.model},
                   {"backend", a.backend},
                   {"flip_average", a.flip_average},
                   {"windows", windows},
                   {"full_frame_windows", full},
                   {"period_us", a.period_us},
                   {"threshold", a.threshold},
                   {"inference_ms_per_window", windows ? 1e3 * infer_s / double(windows) : 0.0}};
  j["detections"] = nlohmann::json::array();
  for (const auto& d : found) j["detections"].push_back(detectionJson(d));
  if (a.json) {
    emitJson(j);
    return;
  }
  std::cout << fmt::format("{} windows ({} full frame), {} with a ball, {:.1f} ms per window\n",
                           windows, full, found.size(),
                           windows ? 1e3 * infer_s / double(windows) : 0.0);
  Table t({"t (us)", "x (px)", "y (px)", "r (px)", "v (px/ms)", "confidence"});
  for (std::size_t i = 0; i < found.size(); i += std::max<std::size_t>(1, found.size() / 10)) {
    const auto& d = found[i];
    t.row({std::to_string(d.t_us), fmt::format("{:.1f}", d.x_px), fmt::format("{:.1f}", d.y_px),
           fmt::format("{:.1f}", d.r_px),
           fmt::format("({:+.2f}, {:+.2f})", d.vx_px_per_ms, d.vy_px_per_ms),
           fmt::format("{:.2f}", d.confidence)});
  }
  std::cout << t.str();
}

// ------------------------------------------------------------------------------------------
// eval detector / real-crops

struct EvalDetArgs {
  bool flip_average = false;
  std::string backend = "libtorch";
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

nlohmann::json metricsJson(const eval::DetectorMetrics& m) {
  const auto ms = [](const eval::MeanStd& v) {
    return nlohmann::json{{"mean", v.mean}, {"std", v.std}, {"n", v.n}};
  };
  return {{"windows", m.windows},
          {"visible", m.visible},
          {"detected", m.detected},
          {"detection_rate", m.detectionRate()},
          {"error_px", ms(m.error_px)},
          {"median_error_px", m.median_error_px},
          {"iou", ms(m.iou)},
          {"radius_error_px", ms(m.radius_error_px)},
          {"speed_error_px_per_ms", ms(m.speed_error_px_per_ms)},
          {"angle_error_deg", ms(m.angle_error_deg)},
          {"absent", m.absent},
          {"false_positives", m.false_positives},
          {"false_positive_rate", m.falsePositiveRate()},
          {"ball_free_crops", m.ball_free},
          {"ball_free_false_positives", m.ball_free_false_positives},
          {"ball_free_false_positive_rate", m.ballFreeFalsePositiveRate()}};
}

/// The speed bins of the detector evaluation's breakdown (px/ms): a ball at rest or at the top
/// of a toss, slow, and the rest.
const std::vector<double> kSpeedEdges{0.0, 0.25, 1.0, 3.0};
/// The bins of the events on the ball's path per window (--by-ball-events).
const std::vector<std::size_t> kBallEventEdges{0, 100, 200, 400, 800};
/// The direction sectors of --by-direction: right, down-right, ... (image directions, y down).
constexpr int kDirectionSectors = 8;

nlohmann::json directionJson(const eval::DirectionBin& b) {
  return {{"min_px_per_ms", b.min_px_per_ms},
          {"max_px_per_ms", std::isfinite(b.max_px_per_ms) ? nlohmann::json(b.max_px_per_ms)
                                                           : nlohmann::json(nullptr)},
          {"direction", eval::directionName(b, kDirectionSectors)},
          {"direction_deg", b.centre_deg},
          {"visible", b.visible},
          {"detected", b.detected},
          {"error_px", b.error_px.mean},
          {"along_px", {{"mean", b.along_px.mean}, {"std", b.along_px.std}}},
          {"across_px", {{"mean", b.across_px.mean}, {"std", b.across_px.std}}},
          {"median_centroid_along_px", b.median_centroid_along_px}};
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
  return b.angle_error_deg.n ? fmt::format("{:+.2f}", b.median_along_px) : std::string("-");
}

void runEvalDetector(const EvalDetArgs& a) {
  detect::Detector model = loadModel(a.model, a.backend, a.threads, a.flip_average);
  if (model.config().in_channels != 2)
    throw Error(a.model + ": recordings need a 2-channel surface model");
  const auto recs = expandRecordings(a.recordings);
  // One group per lab, in the order met.
  std::vector<std::pair<std::string, std::vector<fs::path>>> labs;
  for (const auto& r : recs) {
    const std::string lab = sim::readRecordingInfo(r, sim::FrameFiles::Optional).lab;
    auto it = std::find_if(labs.begin(), labs.end(), [&](const auto& g) { return g.first == lab; });
    if (it == labs.end()) {
      labs.push_back({lab, {}});
      it = labs.end() - 1;
    }
    it->second.push_back(r);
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
                     {"crop_px", a.crop},
                     {"jitter_px", a.jitter},
                     {"period_us", a.period_us},
                     {"threshold", a.threshold}};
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
             {"detection_rate", b.detectionRate()},
             {"error_px", b.error_px.mean},
             {"angle_error_deg", b.angle_error_deg.mean},
             {"angle_n", b.angle_error_deg.n},
             {"median_along_px", b.median_along_px}});
      if (a.by_camera)
        for (const auto& [cam, ws] : eval::byCameraName(r.windows)) {
          nlohmann::json cj{{"camera", cam}};
          for (const auto& b : eval::bySpeed(ws, kSpeedEdges))
            cj["by_speed"].push_back({{"min_px_per_ms", b.min_px_per_ms},
                                      {"visible", b.visible},
                                      {"detected", b.detected},
                                      {"error_px", b.error_px.mean},
                                      {"median_along_px", b.median_along_px}});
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
               {"error_px", b.error_px.mean},
               {"median_along_px", b.median_along_px},
               {"median_centroid_along_px", b.median_centroid_along_px}});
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
                                     {"error_px", d.metrics.error_px.mean},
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
    return v.n ? fmt::format("{:.{}f} +- {:.{}f}", v.mean, digits, v.std, digits) : "-";
  };
  const auto signedPm = [](const eval::MeanStd& v) {
    return v.n ? fmt::format("{:+.2f} +- {:.2f}", v.mean, v.std) : std::string("-");
  };
  if (a.md) {
    std::cout << "| lab | windows (ball visible / not) | error (px) | IoU | detection | "
                 "velocity magnitude error (px/ms) | velocity angle error (deg) | radius error "
                 "(px) | false positives (no visible ball / crops away from it) |\n"
                 "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& [lab, r] : results) {
      const auto& m = r.all;
      std::cout << fmt::format(
          "| {} | {} / {} | {} | {} | {:.1f} % | {} | {} | {} | {} / {} |\n", lab, m.visible,
          m.absent, pm(m.error_px, 2), pm(m.iou, 2), 100 * m.detectionRate(),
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
        std::cout << fmt::format("| {} | {} | {} | {:.1f} % | {} | {} | {} |\n", lab,
                                 speedBinName(b), b.visible, 100 * b.detectionRate(),
                                 pm(b.error_px, 2), pm(b.angle_error_deg, 1), alongText(b));
    if (a.by_camera) {
      std::cout
          << "\n| lab | camera | true image speed (px/ms) | windows | detection | error (px) | "
             "velocity angle error (deg) | offset along the motion (px, median) |\n"
             "|---|---|---|---|---|---|---|---|\n";
      for (const auto& [lab, r] : results)
        for (const auto& [cam, bins] : eval::bySpeedPerCamera(r.windows, kSpeedEdges))
          for (const auto& b : bins)
            std::cout << fmt::format("| {} | {} | {} | {} | {:.1f} % | {} | {} | {} |\n", lab, cam,
                                     speedBinName(b), b.visible, 100 * b.detectionRate(),
                                     pm(b.error_px, 2), pm(b.angle_error_deg, 1), alongText(b));
    }
    if (a.by_ball_events) {
      std::cout << "\n| lab | true image speed (px/ms) | events on the ball's path | windows | "
                   "detection | error (px) | offset along the motion (px, median) | path events' "
                   "centroid along the motion (px, median) |\n"
                   "|---|---|---|---|---|---|---|---|\n";
      for (const auto& [lab, r] : results)
        for (const auto& b : eval::byBallEvents(r.windows, kSpeedEdges, kBallEventEdges))
          std::cout << fmt::format("| {} | {} | {} | {} | {:.1f} % | {} | {:+.2f} | {:+.2f} |\n",
                                   lab, speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                                   ballEventsBinName(b), b.visible, 100 * b.detectionRate(),
                                   pm(b.error_px, 2), b.median_along_px,
                                   b.median_centroid_along_px);
    }
    if (a.by_direction) {
      std::cout << "\n| lab | true image speed (px/ms) | direction of motion (image) | windows | "
                   "detection | error (px) | offset along the motion (px, mean +- std) | offset "
                   "across it, to its right (px) | path events' centroid along the motion (px, "
                   "median) |\n"
                   "|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& [lab, r] : results)
        for (const auto& b : eval::byDirection(r.windows, kSpeedEdges, kDirectionSectors))
          std::cout << fmt::format("| {} | {} | {} | {} | {:.1f} % | {} | {} | {} | {:+.2f} |\n",
                                   lab, speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                                   eval::directionName(b, kDirectionSectors), b.visible,
                                   100 * b.detectionRate(), pm(b.error_px, 2), signedPm(b.along_px),
                                   signedPm(b.across_px), b.median_centroid_along_px);
      if (a.by_camera) {
        std::cout << "\n| lab | camera | true image speed (px/ms) | direction of motion (image) | "
                     "windows | detection | error (px) | offset along the motion (px, mean +- "
                     "std) | offset across it, to its right (px) |\n"
                     "|---|---|---|---|---|---|---|---|---|\n";
        for (const auto& [lab, r] : results)
          for (const auto& [cam, ws] : eval::byCameraName(r.windows))
            for (const auto& b : eval::byDirection(ws, kSpeedEdges, kDirectionSectors))
              std::cout << fmt::format("| {} | {} | {} | {} | {} | {:.1f} % | {} | {} | {} |\n",
                                       lab, cam, speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                                       eval::directionName(b, kDirectionSectors), b.visible,
                                       100 * b.detectionRate(), pm(b.error_px, 2),
                                       signedPm(b.along_px), signedPm(b.across_px));
      }
    }
    if (a.by_recording) {
      std::cout << "\n| lab | recording / camera | windows (ball visible) | detection | error (px) "
                   "| contrast | cut-off (Hz) | lag (ms) | refractory (us) | shot noise (Hz) |\n"
                   "|---|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& d : draws)
        std::cout << fmt::format(
            "| {} | {} | {} | {:.1f} % | {} | {:.2f} | {:.0f} | {:.2f} | {:.0f} | {:.2f} |\n",
            d.lab, d.camera, d.metrics.visible, 100 * d.metrics.detectionRate(),
            pm(d.metrics.error_px, 2), d.contrast, d.cutoff_hz, d.lagMs(), d.refractory_us,
            d.shot_noise_hz);
      if (!fit) {
        std::cout << "\nNo fit of the error on the draws: " << no_fit << "\n";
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
    std::cout << fmt::format("lab {}: {} windows, {:.2f} ms inference per window, {:.0f} s\n", lab,
                             r.all.windows, r.inference_ms_per_window, r.wall_s);
    Table t({"camera", "visible", "detection", "error (px)", "IoU", "speed error (px/ms)",
             "angle error (deg)", "absent", "false positives", "ball-free crops: FP"});
    auto rows = r.per_recording;
    rows.emplace_back("all", r.all);
    for (const auto& [name, m] : rows)
      t.row({name, std::to_string(m.visible), fmt::format("{:.1f} %", 100 * m.detectionRate()),
             pm(m.error_px, 2), pm(m.iou, 2), pm(m.speed_error_px_per_ms, 2),
             pm(m.angle_error_deg, 1), std::to_string(m.absent),
             fmt::format("{:.1f} %", 100 * m.falsePositiveRate()),
             fmt::format("{:.1f} % of {}", 100 * m.ballFreeFalsePositiveRate(), m.ball_free)});
    std::cout << t.str() << "\n";
    Table ts({"true image speed (px/ms)", "visible", "detection", "error (px)", "angle error (deg)",
              "along the motion (px, median)"});
    for (const auto& b : eval::bySpeed(r.windows, kSpeedEdges))
      ts.row({speedBinName(b), std::to_string(b.visible),
              fmt::format("{:.1f} %", 100 * b.detectionRate()), pm(b.error_px, 2),
              pm(b.angle_error_deg, 1), alongText(b)});
    std::cout << ts.str() << "\n";
    if (a.by_camera) {
      Table tc({"camera", "true image speed (px/ms)", "visible", "detection", "error (px)",
                "angle error (deg)", "along the motion (px, median)"});
      for (const auto& [cam, bins] : eval::bySpeedPerCamera(r.windows, kSpeedEdges))
        for (const auto& b : bins)
          tc.row({cam, speedBinName(b), std::to_string(b.visible),
                  fmt::format("{:.1f} %", 100 * b.detectionRate()), pm(b.error_px, 2),
                  pm(b.angle_error_deg, 1), alongText(b)});
      std::cout << tc.str() << "\n";
    }
    if (a.by_ball_events) {
      Table tb({"true image speed (px/ms)", "events on the ball's path", "visible", "detection",
                "error (px)", "along the motion (px, median)", "events' centroid along (px)"});
      for (const auto& b : eval::byBallEvents(r.windows, kSpeedEdges, kBallEventEdges))
        tb.row({speedRangeName(b.min_px_per_ms, b.max_px_per_ms), ballEventsBinName(b),
                std::to_string(b.visible), fmt::format("{:.1f} %", 100 * b.detectionRate()),
                pm(b.error_px, 2), fmt::format("{:+.2f}", b.median_along_px),
                fmt::format("{:+.2f}", b.median_centroid_along_px)});
      std::cout << tb.str() << "\n";
    }
    if (a.by_direction) {
      Table tr({"true image speed (px/ms)", "direction (image)", "visible", "detection",
                "error (px)", "along the motion (px)", "across, to its right (px)",
                "events' centroid along (px)"});
      for (const auto& b : eval::byDirection(r.windows, kSpeedEdges, kDirectionSectors))
        tr.row({speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                eval::directionName(b, kDirectionSectors), std::to_string(b.visible),
                fmt::format("{:.1f} %", 100 * b.detectionRate()), pm(b.error_px, 2),
                signedPm(b.along_px), signedPm(b.across_px),
                fmt::format("{:+.2f}", b.median_centroid_along_px)});
      std::cout << tr.str() << "\n";
      if (a.by_camera) {
        Table tcd({"camera", "true image speed (px/ms)", "direction (image)", "visible",
                   "detection", "error (px)", "along the motion (px)",
                   "across, to its right (px)"});
        for (const auto& [cam, ws] : eval::byCameraName(r.windows))
          for (const auto& b : eval::byDirection(ws, kSpeedEdges, kDirectionSectors))
            tcd.row({cam, speedRangeName(b.min_px_per_ms, b.max_px_per_ms),
                     eval::directionName(b, kDirectionSectors), std::to_string(b.visible),
                     fmt::format("{:.1f} %", 100 * b.detectionRate()), pm(b.error_px, 2),
                     signedPm(b.along_px), signedPm(b.across_px)});
        std::cout << tcd.str() << "\n";
      }
    }
  }
  if (a.by_recording) {
    Table td({"lab", "recording / camera", "visible", "detection", "error (px)", "contrast",
              "cut-off (Hz)", "lag (ms)", "refractory (us)", "shot noise (Hz)"});
    for (const auto& d : draws)
      td.row({d.lab, d.camera, std::to_string(d.metrics.visible),
              fmt::format("{:.1f} %", 100 * d.metrics.detectionRate()), pm(d.metrics.error_px, 2),
              fmt::format("{:.2f}", d.contrast), fmt::format("{:.0f}", d.cutoff_hz),
              fmt::format("{:.2f}", d.lagMs()), fmt::format("{:.0f}", d.refractory_us),
              fmt::format("{:.2f}", d.shot_noise_hz)});
    std::cout << "every recording's cameras and the sensor parameters they were simulated with\n"
              << td.str() << "\n";
    if (!fit) {
      std::cout << "no fit of the error on the draws: " << no_fit << "\n";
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
  std::string backend = "libtorch";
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
  const auto ms = [](const eval::MeanStd& v) {
    return nlohmann::json{{"mean", v.mean}, {"std", v.std}, {"n", v.n}};
  };
  Table t({"recording", "ticks", "measured", "3D position (mm)", "median (mm)", "3D velocity (m/s)",
           "tracked position (mm)", "tracked velocity (m/s)"});
  for (const auto& r : recs) {
    const auto res = eval::evaluateDetectorTracking(model, r, cfg);
    j["recordings"].push_back({{"path", r.string()},
                               {"ticks", res.ticks},
                               {"measured", res.measured},
                               {"with_velocity", res.with_velocity},
                               {"position_error_mm", ms(res.position_error_mm)},
                               {"median_position_error_mm", res.median_position_error_mm},
                               {"velocity_error_mps", ms(res.velocity_error_mps)},
                               {"tracked_position_error_mm", ms(res.tracked_position_error_mm)},
                               {"tracked_velocity_error_mps", ms(res.tracked_velocity_error_mps)},
                               {"segments", res.segments},
                               {"searches", res.searches},
                               {"lost_ticks", res.lost_ticks}});
    const auto pm = [](const eval::MeanStd& v, int d) {
      return fmt::format("{:.{}f} +- {:.{}f}", v.mean, d, v.std, d);
    };
    t.row({r.string(), std::to_string(res.ticks), std::to_string(res.measured),
           pm(res.position_error_mm, 1), fmt::format("{:.1f}", res.median_position_error_mm),
           pm(res.velocity_error_mps, 2), pm(res.tracked_position_error_mm, 1),
           pm(res.tracked_velocity_error_mps, 2)});
  }
  if (a.json) {
    emitJson(j);
    return;
  }
  std::cout << t.str();
}

struct TuneBaselinesArgs {
  std::vector<std::string> recordings;
  std::string out;
  std::vector<std::string> methods;
  double miss_penalty_px = 20.0;
  int passes = 1;
  bool json = false;
  bool quiet = false;
};

void runTuneBaselines(const TuneBaselinesArgs& a) {
  const auto recs = expandRecordings(a.recordings);
  eval::TuningConfig tc;
  tc.miss_penalty_px = a.miss_penalty_px;
  tc.passes = a.passes;
  if (!a.methods.empty()) {
    for (const auto& m : a.methods) (void)detect::makeBaseline(m, {64, 64});
    std::erase_if(tc.grid, [&](const eval::TuningParameter& p) {
      return std::find(a.methods.begin(), a.methods.end(), p.method) == a.methods.end();
    });
  }
  Progress bar("eval tune-baselines", 1.0, !a.quiet && !a.json);
  const auto res =
      eval::tuneBaselines(recs, eval::BaselineEvalConfig{}, tc, [&](double f) { bar.update(f); });
  bar.finish();
  std::ofstream out(a.out);
  if (!out) throw Error(a.out + ": cannot write");
  std::string data;
  for (const auto& r : a.recordings) data += " " + r;
  out << "# Parameters of the classical baselines (docs/baselines.md), tuned by\n"
      << "#   rallies eval tune-baselines" << data << " --out " << a.out << "\n"
      << fmt::format(
             "# ({} recordings, miss penalty {:g} px, {} pass(es), {:.0f} s). Objective "
             "(px) per method, start -> tuned:",
             recs.size(), a.miss_penalty_px, a.passes, res.wall_s);
  for (const auto& [m, j] : res.objective_px)
    out << fmt::format(" {} {:.2f} -> {:.2f};", m, j.first, j.second);
  out << "\n" << detect::toYaml(res.configs);
  if (!out) throw Error(a.out + ": write failed");
  if (a.json) {
    nlohmann::json j{{"recordings", recs.size()}, {"out", a.out}, {"wall_s", res.wall_s}};
    for (const auto& t : res.trials)
      j["trials"].push_back({{"method", t.method},
                             {"parameter", t.name},
                             {"value", t.value},
                             {"objective_px", t.objective_px},
                             {"detection_rate", t.detection_rate},
                             {"error_px", t.error_px}});
    for (const auto& [m, v] : res.objective_px)
      j["objective_px"][m] = {{"start", v.first}, {"tuned", v.second}};
    emitJson(j);
    return;
  }
  Table t({"method", "parameter", "value", "objective (px)", "detection rate", "error (px)"});
  for (const auto& x : res.trials)
    t.row({x.method, x.name, x.name == "(start)" ? "-" : fmt::format("{:g}", x.value),
           fmt::format("{:.2f}", x.objective_px), fmt::format("{:.1f} %", 100 * x.detection_rate),
           fmt::format("{:.2f}", x.error_px)});
  std::cout << t.str() << fmt::format("\nwrote {} ({:.0f} s)\n", a.out, res.wall_s);
}

struct RealCropsArgs {
  bool flip_average = false;
  std::string backend = "libtorch";
  std::string crops;
  std::string per_crop;
  std::string png;
  int png_crops = 12;
  std::string model;
  double threshold = 0.1;
  int threads = 2;
  bool by_recording = false;
  bool json = false;
};

nlohmann::json biasJson(const eval::LabelBias& b) {
  return {{"median_offset_px", {b.median_offset_px.x(), b.median_offset_px.y()}},
          {"median_along_px", b.median_along_px},
          {"median_across_px", b.median_across_px}};
}

// A model of the real crops' representation (1 ms binary occupancy, one channel); Error for any
// other.
detect::Detector loadRealCropsModel(const std::string& file, const std::string& backend,
                                    int threads, bool flip_average = false) {
  detect::Detector model = loadModel(file, backend, threads, flip_average);
  const auto& in = model.config().input;
  if (in.channels != 1 || in.window_us != 1000)
    throw Error(file +
                ": the real crops need a model of their representation (1 ms binary "
                "occupancy, one channel; `rallies train --sim-crops N`)");
  return model;
}

// `a.png_crops` crops spread evenly over the set, each with its label and the model's answer.
void writeRealCropsFigure(const RealCropsArgs& a, const std::vector<io::EventCrop>& crops,
                          const eval::RealCropsResult& r) {
  const std::size_t n = std::min(crops.size(), std::size_t(a.png_crops));
  std::vector<io::EventCrop> picked;
  std::vector<eval::CropMark> marks;
  std::vector<std::string> captions;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = (2 * k + 1) * crops.size() / (2 * n);  // as eval sim-vs-real --png
    const auto& d = r.per_crop[i].answer;
    picked.push_back(crops[i]);
    const bool found = d.confidence > 0.0;  // a miss keeps confidence 0
    marks.push_back({found, Vec2(d.x_px, d.y_px), d.r_px});
    const double err = (Vec2(d.x_px, d.y_px) - crops[i].centre_px).norm();
    captions.push_back(found ? fmt::format("#{}: {:.1f} px", i, err)
                             : fmt::format("#{}: missed", i));
  }
  eval::CropFigureOptions o;
  o.scale = 4;
  eval::answerFigure(
      picked, marks, captions,
      fmt::format("{} of {} real crops; red: label (8 px disc), green: model", n, crops.size()), 6,
      o)
      .savePng(a.png);
}

void runRealCrops(const RealCropsArgs& a) {
  detect::Detector model = loadRealCropsModel(a.model, a.backend, a.threads, a.flip_average);
  const auto crops = io::readEventCrops(a.crops);
  const auto r = eval::evaluateRealCrops(model, crops, a.threshold);
  if (!a.per_crop.empty()) {
    std::ofstream out(a.per_crop);
    if (!out) throw Error(a.per_crop + ": cannot write");
    out << "index,label_x,label_y,x,y,r,vx,vy,confidence,centroid_x,centroid_y\n";
    for (std::size_t i = 0; i < crops.size(); ++i) {
      const auto& p = r.per_crop[i];
      out << fmt::format(
          "{},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.4f},{:.3f},{:.3f}\n", i,
          crops[i].centre_px.x(), crops[i].centre_px.y(), p.answer.x_px, p.answer.y_px,
          p.answer.r_px, p.answer.vx_px_per_ms, p.answer.vy_px_per_ms, p.answer.confidence,
          p.centroid_x_px, p.centroid_y_px);
    }
  }
  if (!a.png.empty()) writeRealCropsFigure(a, crops, r);
  std::vector<eval::RealCropRecording> recs;
  eval::RealCropSpread within;
  if (a.by_recording) {
    recs = eval::realCropsByRecording(crops, r);
    within = eval::realCropsWithinRecordings(crops, r);
  }
  if (a.json) {
    nlohmann::json rj = nlohmann::json::array();
    for (const auto& x : recs)
      rj.push_back({{"first", x.first},
                    {"crops", x.crops},
                    {"detected", x.detected},
                    {"median_step_px", {x.median_step_px.x(), x.median_step_px.y()}},
                    {"median_error_px", x.median_error_px},
                    {"centroid_median_error_px", x.centroid_median_error_px},
                    {"bias", biasJson(x.bias)},
                    {"centroid_bias", biasJson(x.centroid_bias)},
                    {"label_track_residual_px", x.label_track_residual_px}});
    nlohmann::json dj = nlohmann::json::array();
    for (const auto& g : eval::realCropsByDirection(recs))
      dj.push_back({{"direction", g.direction},
                    {"recordings", g.recordings},
                    {"crops", g.crops},
                    {"median_error_px", g.median_error_px},
                    {"bias", biasJson(g.bias)},
                    {"centroid_bias", biasJson(g.centroid_bias)}});
    emitJson({{"model", a.model},
              {"backend", a.backend},
              {"flip_average", a.flip_average},
              {"recordings", rj},
              {"directions", dj},
              {"within_recordings",
               a.by_recording ? nlohmann::json{{"crops", within.crops},
                                               {"answer_label_px", within.answer_label_px},
                                               {"centroid_label_px", within.centroid_label_px},
                                               {"answer_centroid_px", within.answer_centroid_px},
                                               {"answer_label_lag1", within.answer_label_lag1}}
                              : nlohmann::json()},
              {"crops", r.crops},
              {"detected", r.detected},
              {"detection_rate", r.detectionRate()},
              {"median_error_px", r.median_error_px},
              {"mean_error_px", r.mean_error_px},
              {"centroid_median_error_px", r.centroid_median_error_px},
              {"centroid_mean_error_px", r.centroid_mean_error_px},
              {"median_radius_px", r.median_radius_px},
              {"bias", biasJson(r.bias)},
              {"centroid_bias", biasJson(r.centroid_bias)},
              {"target_median_error_px", 1.5}});
    return;
  }
  Table t({"", "median error (px)", "mean error (px)", "detection", "median offset x, y (px)",
           "along, across the motion (px)"});
  const auto pair = [](double u, double v) { return fmt::format("{:+.2f}, {:+.2f}", u, v); };
  t.row({"model", fmt::format("{:.2f}", r.median_error_px), fmt::format("{:.2f}", r.mean_error_px),
         fmt::format("{:.1f} %", 100 * r.detectionRate()),
         pair(r.bias.median_offset_px.x(), r.bias.median_offset_px.y()),
         pair(r.bias.median_along_px, r.bias.median_across_px)});
  t.row({"event centroid", fmt::format("{:.2f}", r.centroid_median_error_px),
         fmt::format("{:.2f}", r.centroid_mean_error_px), "-",
         pair(r.centroid_bias.median_offset_px.x(), r.centroid_bias.median_offset_px.y()),
         pair(r.centroid_bias.median_along_px, r.centroid_bias.median_across_px)});
  std::cout << fmt::format("{} real crops; target: median <= 1.5 px; offsets: answer minus label\n",
                           r.crops)
            << t.str();
  if (!a.by_recording) return;
  Table rt({"first crop", "crops", "step per label (px)", "model error (px)", "model offset x, y",
            "along, across", "centroid offset x, y", "along, across", "label track (px)"});
  for (const auto& x : recs)
    rt.row({std::to_string(x.first), std::to_string(x.crops),
            pair(x.median_step_px.x(), x.median_step_px.y()),
            fmt::format("{:.2f}", x.median_error_px),
            pair(x.bias.median_offset_px.x(), x.bias.median_offset_px.y()),
            pair(x.bias.median_along_px, x.bias.median_across_px),
            pair(x.centroid_bias.median_offset_px.x(), x.centroid_bias.median_offset_px.y()),
            pair(x.centroid_bias.median_along_px, x.centroid_bias.median_across_px),
            fmt::format("{:.2f}", x.label_track_residual_px)});
  std::cout << fmt::format(
                   "\n{} recordings (a recording starts at a label on the crop centre); medians "
                   "per recording; label track: how far each label lies from a cubic through its "
                   "8 neighbours\n",
                   recs.size())
            << rt.str();
  Table dt({"direction of motion", "recordings", "crops", "model error (px)", "model along, across",
            "centroid along, across"});
  for (const auto& g : eval::realCropsByDirection(recs))
    dt.row({g.direction, std::to_string(g.recordings), std::to_string(g.crops),
            fmt::format("{:.2f}", g.median_error_px),
            pair(g.bias.median_along_px, g.bias.median_across_px),
            pair(g.centroid_bias.median_along_px, g.centroid_bias.median_across_px)});
  std::cout << "\nby the image direction of the recording's motion (x right, y down; medians over "
               "recordings)\n"
            << dt.str();
  Table wt({"inside each recording, its median offset removed", "median distance (px)"});
  wt.row({"model answer from label", fmt::format("{:.2f}", within.answer_label_px)});
  wt.row({"event centroid from label", fmt::format("{:.2f}", within.centroid_label_px)});
  wt.row({"model answer from event centroid", fmt::format("{:.2f}", within.answer_centroid_px)});
  std::cout << fmt::format(
                   "\n{} crops with an answer and events; the answer-minus-label offset, its "
                   "recording's mean removed, has a lag-1 autocorrelation of {:.2f} over "
                   "consecutive crops (1: a smooth drift, 0: independent noise)\n",
                   within.crops, within.answer_label_lag1)
            << wt.str();
}

// ------------------------------------------------------------------------------------------
// eval baselines

struct BaselinesArgs {
  std::string backend = "libtorch";
  std::vector<std::string> recordings;
  std::string model;
  std::vector<std::string> methods;
  std::string real_crops;
  std::string real_crops_model;
  std::string config;
  int threads = 1;
  bool json = false;
  bool md = false;
  bool quiet = false;
};

// The estimators of an agreement table, in their order.
std::vector<std::string> agreementNames(const std::vector<eval::AnswerAgreement>& g) {
  std::vector<std::string> names;
  for (const auto& x : g) {
    for (const auto* n : {&x.a, &x.b})
      if (std::find(names.begin(), names.end(), *n) == names.end()) names.push_back(*n);
  }
  return names;
}

// The agreement as a symmetric matrix: one row per estimator, its name first, and last the
// mean of its distances to the others.
std::vector<std::vector<std::string>> agreementRows(const std::vector<eval::AnswerAgreement>& g) {
  const auto names = agreementNames(g);
  std::vector<std::vector<std::string>> rows;
  for (const auto& r : names) {
    std::vector<std::string> line{r};
    double sum = 0;
    int n = 0;
    for (const auto& c : names) {
      std::string cell = "-";
      for (const auto& x : g)
        if ((x.a == r && x.b == c) || (x.a == c && x.b == r)) {
          cell = fmt::format("{:.2f}", x.median_distance_px);
          sum += x.median_distance_px;
          ++n;
        }
      line.push_back(cell);
    }
    line.push_back(n ? fmt::format("{:.2f}", sum / n) : "-");
    rows.push_back(line);
  }
  return rows;
}

// How far the labels, the real-crop model (with --real-crops-model), the methods and the
// crops' centroids lie from each other on the real crops.
std::vector<eval::AnswerAgreement> realCropsAgreement(
    const BaselinesArgs& a, const std::vector<io::EventCrop>& crops,
    const std::vector<eval::RealCropsBaseline>& real, std::size_t* common) {
  std::vector<eval::CropAnswers> sets;
  eval::CropAnswers labels{"label", {}}, centroid{"centroid", {}};
  for (const auto& c : crops) {
    labels.centre_px.emplace_back(c.centre_px);
    centroid.centre_px.push_back(c.centroid());
  }
  sets.push_back(labels);
  if (!a.real_crops_model.empty()) {
    detect::Detector model = loadRealCropsModel(a.real_crops_model, a.backend, a.threads);
    const auto r = eval::evaluateRealCrops(model, crops);
    eval::CropAnswers m{"model", {}};
    for (const auto& p : r.per_crop)
      m.centre_px.push_back(p.answer.confidence > 0.0
                                ? std::optional<Vec2>(Vec2(p.answer.x_px, p.answer.y_px))
                                : std::nullopt);
    sets.push_back(m);
  }
  for (const auto& x : real) sets.push_back({x.method, x.answers_px});
  sets.push_back(centroid);
  return eval::answerAgreement(sets, common);
}

void runEvalBaselines(const BaselinesArgs& a) {
  if (!a.real_crops_model.empty() && a.real_crops.empty())
    throw Error("eval baselines: --real-crops-model needs --real-crops DIR");
  std::optional<detect::Detector> cnn;
  if (!a.model.empty()) cnn.emplace(loadModel(a.model, a.backend, a.threads));
  if (a.recordings.empty() && a.real_crops.empty())
    throw Error("eval baselines: give recordings, --real-crops DIR, or both");
  const bool with_recordings = !a.recordings.empty();
  const auto recs =
      with_recordings ? expandRecordings(a.recordings) : std::vector<std::filesystem::path>{};
  eval::BaselineEvalConfig cfg;
  if (!a.methods.empty()) cfg.methods = a.methods;
  if (!a.config.empty()) cfg.configs = detect::loadBaselineConfigs(a.config);
  eval::BaselineEvalResult res;
  if (with_recordings) {
    Progress bar("eval baselines", 1.0, !a.quiet && !a.json && !a.md);
    res =
        eval::evaluateBaselines(recs, cfg, cnn ? &*cnn : nullptr, [&](double f) { bar.update(f); });
    bar.finish();
  }
  std::vector<eval::RealCropsBaseline> real;
  std::vector<eval::AnswerAgreement> agreement;
  std::size_t agreement_crops = 0;
  if (!a.real_crops.empty()) {
    const auto crops = io::readEventCrops(a.real_crops);
    real = eval::baselinesOnRealCrops(crops, cfg.configs);
    agreement = realCropsAgreement(a, crops, real, &agreement_crops);
  }
  if (a.json) {
    nlohmann::json j{{"recordings", recs.size()},
                     {"config", a.config.empty() ? "defaults" : a.config},
                     {"trajectories", res.trajectories},
                     {"labels", res.labels},
                     {"wall_s", res.wall_s}};
    for (const auto& m : res.methods)
      j["methods"].push_back({{"method", m.method},
                              {"trajectories", m.trajectories},
                              {"initialised", m.initialised},
                              {"detection_rate", m.detection_rate},
                              {"labels", m.labels},
                              {"answered", m.answered},
                              {"error_px", {{"mean", m.error_px.mean}, {"std", m.error_px.std}}},
                              {"iou", {{"mean", m.iou.mean}, {"std", m.iou.std}}},
                              {"update_rate_hz", m.update_rate_hz},
                              {"capped_error_px", m.capped_error_px}});
    const auto bias = [](const eval::LabelBias& x) {
      return nlohmann::json{{"median_offset_px", {x.median_offset_px.x(), x.median_offset_px.y()}},
                            {"median_along_px", x.median_along_px},
                            {"median_across_px", x.median_across_px}};
    };
    for (const auto& r : real) {
      nlohmann::json dirs = nlohmann::json::array();
      for (const auto& g : r.by_direction)
        dirs.push_back({{"direction", g.direction},
                        {"recordings", g.recordings},
                        {"crops", g.crops},
                        {"median_error_px", g.median_error_px},
                        {"bias", bias(g.bias)}});
      j["real_crops"].push_back({{"method", r.method},
                                 {"crops", r.crops},
                                 {"answered", r.answered},
                                 {"median_error_px", r.median_error_px},
                                 {"mean_error_px", r.mean_error_px},
                                 {"bias", bias(r.bias)},
                                 {"by_direction", dirs}});
    }
    for (const auto& g : agreement)
      j["real_crops_agreement"].push_back(
          {{"a", g.a}, {"b", g.b}, {"median_distance_px", g.median_distance_px}});
    if (!agreement.empty()) j["real_crops_agreement_crops"] = agreement_crops;
    emitJson(j);
    return;
  }
  const std::map<std::string, std::string> paper{
      {"median", "3.13 +- 2.84 | n/a | 36.0 % | 13750"},
      {"particle", "3.10 +- 2.78 | 0.63 | 36.0 % | 3493"},
      {"eros-hough", "3.03 +- 2.54 | 0.64 | 36.0 % | 4136"},
      {"alberico", "4.31 +- 4.22 | 0.75 | 98.2 % | 200"},
      {"cnn", "0.75 +- 2.95 | 0.80 | 96.8 % | 400 (3 cameras, GPU)"}};
  if (a.md) {
    if (with_recordings)
      std::cout
          << fmt::format("{} trajectories ({} labels) in {} recordings\n\n", res.trajectories,
                         res.labels, recs.size())
          << "| method | error (px) | IoU | detection rate | update rate (Hz, one thread) | "
             "paper: error | IoU | detection | rate |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& m : res.methods) {
      const auto it = paper.find(m.method);
      std::cout << fmt::format(
          "| {} | {:.2f} +- {:.2f} | {:.2f} | {:.1f} % ({}/{}) | {:.0f} | {} |\n", m.method,
          m.error_px.mean, m.error_px.std, m.iou.mean, 100 * m.detection_rate,
          m.method == "cnn" ? m.answered : m.initialised,
          m.method == "cnn" ? m.labels : m.trajectories, m.update_rate_hz,
          it == paper.end() ? "- | - | - | -" : it->second);
    }
    if (!real.empty()) {
      std::cout
          << "\n| method on the real crops | median error (px) | mean error (px) | answered | "
             "median offset x, y (px) | along, across the motion (px) |\n"
             "|---|---|---|---|---|---|\n";
      for (const auto& r : real)
        std::cout << fmt::format(
            "| {} | {:.2f} | {:.2f} | {:.1f} % | {:+.2f}, {:+.2f} | {:+.2f}, {:+.2f} |\n", r.method,
            r.median_error_px, r.mean_error_px,
            r.crops ? 100.0 * double(r.answered) / double(r.crops) : 0.0,
            r.bias.median_offset_px.x(), r.bias.median_offset_px.y(), r.bias.median_along_px,
            r.bias.median_across_px);
      std::cout << "\nBy the image direction of the recording's motion (medians over recordings, "
                   "as `rallies eval real-crops --by-recording` gives them for a model):\n\n"
                   "| method | direction of motion | recordings | crops | median error (px) | "
                   "along, across the motion (px) |\n|---|---|---|---|---|---|\n";
      for (const auto& r : real)
        for (const auto& g : r.by_direction)
          std::cout << fmt::format("| {} | {} | {} | {} | {:.2f} | {:+.2f}, {:+.2f} |\n", r.method,
                                   g.direction, g.recordings, g.crops, g.median_error_px,
                                   g.bias.median_along_px, g.bias.median_across_px);
      const auto names = agreementNames(agreement);
      std::string sep;
      for (std::size_t k = 0; k < names.size(); ++k) sep += "---|";
      std::cout << fmt::format(
          "\nMedian distance between the answers (px), over the {} crops that every one "
          "answered:\n\n| | {} | mean to the others |\n|---|{}---|\n",
          agreement_crops, fmt::join(names, " | "), sep);
      for (const auto& line : agreementRows(agreement))
        std::cout << "| " << fmt::format("{}", fmt::join(line, " | ")) << " |\n";
    }
    return;
  }
  if (with_recordings) {
    std::cout << fmt::format("{} trajectories, {} labels, {:.0f} s\n", res.trajectories, res.labels,
                             res.wall_s);
    Table t({"method", "error (px)", "IoU", "detection rate", "update rate (Hz)"});
    for (const auto& m : res.methods)
      t.row({m.method, fmt::format("{:.2f} +- {:.2f}", m.error_px.mean, m.error_px.std),
             fmt::format("{:.2f}", m.iou.mean), fmt::format("{:.1f} %", 100 * m.detection_rate),
             fmt::format("{:.0f}", m.update_rate_hz)});
    std::cout << t.str();
  }
  if (!real.empty()) {
    Table r({"real crops", "median error (px)", "mean error (px)", "answered",
             "median offset x, y (px)", "along, across (px)"});
    for (const auto& x : real)
      r.row({x.method, fmt::format("{:.2f}", x.median_error_px),
             fmt::format("{:.2f}", x.mean_error_px), std::to_string(x.answered),
             fmt::format("{:+.2f}, {:+.2f}", x.bias.median_offset_px.x(),
                         x.bias.median_offset_px.y()),
             fmt::format("{:+.2f}, {:+.2f}", x.bias.median_along_px, x.bias.median_across_px)});
    std::cout << "\n" << r.str();
    Table d({"real crops", "direction of motion", "recordings", "crops", "median error (px)",
             "along, across (px)"});
    for (const auto& x : real)
      for (const auto& g : x.by_direction)
        d.row({x.method, g.direction, std::to_string(g.recordings), std::to_string(g.crops),
               fmt::format("{:.2f}", g.median_error_px),
               fmt::format("{:+.2f}, {:+.2f}", g.bias.median_along_px, g.bias.median_across_px)});
    std::cout << "\nby the image direction of the recordings' motion (medians over recordings)\n"
              << d.str();
    std::vector<std::string> head{""};
    for (const auto& n : agreementNames(agreement)) head.push_back(n);
    head.push_back("mean to the others");
    Table g(head);
    for (const auto& line : agreementRows(agreement)) g.row(line);
    std::cout << fmt::format(
                     "\nmedian distance between the answers (px), over the {} crops that every "
                     "one answered\n",
                     agreement_crops)
              << g.str();
  }
}

// ------------------------------------------------------------------------------------------
// bench detect

struct BenchDetArgs {
  std::string model;
  double width = 0.25;
  int threads = 2;
  int repeats = 20;
  std::string backend = "both";
  bool json = false;
};

void runBenchDetect(const BenchDetArgs& a) {
  detect::setTorchThreads(a.threads);
  detect::setOpenCvThreads(a.threads);
  std::optional<detect::Detector> model;
  if (!a.model.empty()) {
    model.emplace(fs::path(a.model));
  } else {
    detect::ModelConfig mc;
    mc.width = a.width;
    model.emplace(mc, 1);
  }
  const int C = model->config().in_channels;
  struct Case {
    std::string name;
    int batch, h, w, repeats;
  };
  const std::vector<Case> cases{{"full frame 1280x720", 1, 720, 1280, std::max(2, a.repeats / 10)},
                                {"crop 64x64", 1, 64, 64, a.repeats * 5},
                                {"crop 96x96", 1, 96, 96, a.repeats * 5},
                                {"crop 128x128", 1, 128, 128, a.repeats * 2},
                                {"3 cameras, crops 96x96, batched", 3, 96, 96, a.repeats * 2}};
  nlohmann::json j{{"model", a.model.empty() ? "untrained" : a.model},
                   {"width", model->config().width},
                   {"threads", a.threads},
                   {"parameters", detect::parameterCount(model->config())}};
  std::vector<detect::Backend> backends;
  if (a.backend == "both") {
    backends = {detect::Backend::LibTorch, detect::Backend::OpenCv};
  } else {
    backends = {detect::parseBackend(a.backend)};
  }
  std::vector<std::string> head{"case"};
  for (const auto b : backends) head.push_back(std::string(detect::toString(b)) + " ms per window");
  if (backends.size() == 2) head.push_back("opencv / libtorch");
  Table t(head);
  for (const auto& c : cases) {
    std::vector<float> x(std::size_t(c.batch) * C * c.h * c.w, 0.0F);
    for (std::size_t i = 0; i < x.size(); i += 97) x[i] = 0.8F;
    // The backends alternate, three rounds each; the fastest round of each counts.
    std::vector<double> best(backends.size(), 1e300);
    for (int round = 0; round < 3; ++round) {
      for (std::size_t b = 0; b < backends.size(); ++b) {
        model->setBackend(backends[b]);
        model->forward(x, c.batch, c.h, c.w);  // warm-up
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 0; r < c.repeats; ++r) model->forward(x, c.batch, c.h, c.w);
        const double ms =
            1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
            c.repeats;
        best[b] = std::min(best[b], ms / c.batch);
      }
    }
    nlohmann::json cj{{"case", c.name}, {"batch", c.batch}, {"height_px", c.h}, {"width_px", c.w}};
    std::vector<std::string> row{c.name};
    for (std::size_t b = 0; b < backends.size(); ++b) {
      cj[std::string(detect::toString(backends[b])) + "_ms_per_window"] = best[b];
      row.push_back(fmt::format("{:.3f}", best[b]));
    }
    if (backends.size() == 2) row.push_back(fmt::format("{:.2f}", best[1] / best[0]));
    j["cases"].push_back(cj);
    t.row(row);
  }
  if (a.json) {
    emitJson(j);
    return;
  }
  std::cout << fmt::format("width {}, {} threads (fastest of three alternating rounds)\n",
                           model->config().width, a.threads)
            << t.str();
}

}  // namespace

void addDetectorCommands(CLI::App& app, int argc, const char* const* argv) {
  auto ta = std::make_shared<TrainArgs>();
  ta->command = commandLine(argc, argv);
  auto* tr = app.add_subcommand("train", "Train the ball detector (LibTorch, CPU)");
  tr->add_option("data", ta->data, "Recordings or data-set folders (labelled: rallies label)");
  tr->add_option("--out", ta->out, "Model file to write (checkpoints go there too)")->required();
  tr->add_option("--width", ta->width, "Width multiplier (1: the paper's network)")
      ->check(CLI::Range(0.05, 2.0))
      ->capture_default_str();
  tr->add_option("--crop", ta->crop, "Training crop size (px, multiple of 16)")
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
  tr->add_option("--seed", ta->seed, "Seed (weights, samples)")->capture_default_str();
  tr->add_option("--threads", ta->threads, "LibTorch threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  tr->add_option("--labels", ta->labels,
                 "Labels to learn: pipeline (labels.h5, the default) or truth (truth.h5)")
      ->capture_default_str();
  tr->add_option("--cameras", ta->cameras, "Only these event cameras");
  tr->add_option("--label-stride", ta->label_stride, "Use every n-th 1 kHz label")
      ->check(CLI::Range(1, 1000));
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
  tr->add_flag("--resume", ta->resume, "Continue from the checkpoint at --out");
  tr->add_option("--init", ta->init,
                 "Fine-tune: start from this model's weights and network (its width), with a "
                 "fresh optimiser and every loss term at full weight")
      ->check(CLI::ExistingFile);
  tr->add_option("--checkpoint-every", ta->checkpoint_every, "Steps between checkpoints")
      ->check(CLI::Range(0, 100000000));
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
  tr->callback([ta] { runTrain(*ta); });

  struct AverageArgs {
    std::vector<fs::path> models;
    fs::path out;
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
  avg->callback([aa] {
    const detect::Detector m = detect::Detector::average(aa->models);
    m.save(aa->out);
    std::cerr << fmt::format("model average: {} models -> {}\n", aa->models.size(),
                             aa->out.string());
  });

  auto da = std::make_shared<DetectArgs>();
  auto* dc = app.add_subcommand(
      "detect",
      "Run the ball detector on a recording's event camera, or on one event file as a camera "
      "records it (RAW EVT 2.0/2.1/3.0, DAT, HDF5)");
  dc->add_option("recording", da->recording,
                 "Recording folder (with --camera), or an event file (.raw, .dat, .hdf5, .h5)")
      ->required()
      ->check(CLI::ExistingPath);
  dc->add_option("--model", da->model, "Model file")->required();
  dc->add_option("--camera", da->camera,
                 "Event camera name: required for a recording folder; for an event file, the "
                 "name written in the output (default: the file's name without extension)");
  dc->add_option("--geometry", da->geometry,
                 "Sensor size WxH for an event file whose header does not give it");
  dc->add_flag("--skip-invalid", da->skip_invalid,
               "Skip and count invalid words and events of the event file instead of failing");
  dc->add_option("--period-us", da->period_us, "Window end spacing (us; 2500 = 400 Hz)")
      ->check(CLI::Range(100, 1000000));
  dc->add_option("--crop", da->crop,
                 "Crop size (px) around the last detection moved by its velocity; 0: full frames "
                 "only (a lost ball is searched in the full frame)");
  dc->add_option("--threshold", da->threshold, "Confidence threshold")->check(CLI::Range(0.0, 1.0));
  dc->add_option("--threads", da->threads, "Inference threads")->check(CLI::Range(1, 256));
  dc->add_option("--backend", da->backend,
                 "Inference backend: opencv (OpenCV DNN, the faster here: docs/benchmarks.md) or "
                 "libtorch")
      ->capture_default_str();
  dc->add_option("--start", da->start_s, "First window end (s, on the events' clock)");
  dc->add_option("--duration", da->duration_s, "Seconds to process")->check(CLI::Range(0.0, 1e6));
  addFlipAverageOption(dc, da->flip_average);
  dc->add_flag("--json", da->json, "Print the detections as JSON");
  dc->add_flag("--quiet", da->quiet, "No progress bar");
  dc->callback([da] { runDetect(*da); });
}

detect::Detector loadModel(const std::string& file, const std::string& backend, int threads,
                           bool flip_average) {
  const detect::Backend b = detect::parseBackend(backend);
  detect::setTorchThreads(threads);
  detect::setOpenCvThreads(threads);
  detect::Detector model{fs::path(file)};
  model.setBackend(b);
  model.setFlipAveraging(flip_average);
  return model;
}

void addFlipAverageOption(CLI::App* command, bool& flip_average) {
  command->add_flag("--flip-average", flip_average,
                    "Average each answer with those on the crop mirrored three ways (four times "
                    "the inference; docs/detector.md)");
}

void addBackendOption(CLI::App* command, std::string& backend) {
  command
      ->add_option("--backend", backend,
                   "Inference backend: libtorch or opencv (OpenCV DNN on the same weights; the "
                   "faster here, docs/benchmarks.md)")
      ->check(CLI::IsMember({"libtorch", "opencv"}))
      ->capture_default_str();
}

void addEvalDetectorCommands(CLI::App& eval) {
  auto a = std::make_shared<EvalDetArgs>();
  auto* c =
      eval.add_subcommand("detector", "The detector against the recordings' exact truth (Table V)");
  c->add_option("recordings", a->recordings, "Recordings or data-set folders")->required();
  c->add_option("--model", a->model, "Model file")->required();
  c->add_flag("--full-frame", a->full_frame, "Full-frame inference (default: crops)");
  c->add_option("--crop", a->crop, "Crop size (px, multiple of 16)")->capture_default_str();
  c->add_option("--jitter", a->jitter, "Crop placement error per axis (px)")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  c->add_option("--period-us", a->period_us, "Window spacing (us, multiple of 1000)")
      ->check(CLI::Range(1000, 1000000))
      ->capture_default_str();
  c->add_option("--max-windows", a->max_windows, "At most this many windows per camera (0: all)");
  c->add_option("--threshold", a->threshold, "Confidence threshold")->check(CLI::Range(0.0, 1.0));
  c->add_option("--threads", a->threads, "Inference threads")->check(CLI::Range(1, 256));
  addBackendOption(c, a->backend);
  addFlipAverageOption(c, a->flip_average);
  c->add_option("--seed", a->seed, "Seed of the crop placement errors");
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
  c->callback([a] { runEvalDetector(*a); });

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
  dtc->add_option("--threads", dt->threads, "Inference threads")->check(CLI::Range(1, 256));
  addBackendOption(dtc, dt->backend);
  addFlipAverageOption(dtc, dt->flip_average);
  dtc->add_flag("--json", dt->json, "Print JSON");
  dtc->callback([dt] { runDetectorTracking(*dt); });

  auto b = std::make_shared<BaselinesArgs>();
  auto* bc = eval.add_subcommand(
      "baselines", "Prior event-based detectors against the CNN, the paper's protocol (Table IV)");
  bc->add_option("recordings", b->recordings,
                 "Recordings or data-set folders (may be left out with --real-crops)");
  bc->add_option("--model", b->model, "Also the CNN (a 2-channel surface model)");
  bc->add_option("--methods", b->methods,
                 "Only these methods (median, particle, eros-hough, alberico)");
  bc->add_option("--real-crops", b->real_crops, "Also the crop-capable methods on the real crops")
      ->check(CLI::ExistingDirectory);
  bc->add_option("--real-crops-model", b->real_crops_model,
                 "With --real-crops: also this real-crop model (rallies train --sim-crops) in the "
                 "table of how far the answers lie from each other");
  bc->add_option("--config", b->config,
                 "The methods' parameters (YAML, e.g. configs/baselines.yaml; default: the "
                 "documented defaults)")
      ->check(CLI::ExistingFile);
  bc->add_option("--threads", b->threads, "Inference threads for the CNN")
      ->check(CLI::Range(1, 256));
  addBackendOption(bc, b->backend);
  bc->add_flag("--json", b->json, "Print JSON");
  bc->add_flag("--md", b->md, "Print the markdown table of docs/results.md");
  bc->add_flag("--quiet", b->quiet, "No progress bar");
  bc->callback([b] { runEvalBaselines(*b); });

  auto tb = std::make_shared<TuneBaselinesArgs>();
  auto* tbc = eval.add_subcommand(
      "tune-baselines",
      "Tune the classical methods' unpublished parameters on a training split (coordinate "
      "descent over docs/baselines.md's grid) and write them as YAML");
  tbc->add_option("recordings", tb->recordings, "Training recordings or data-set folders")
      ->required();
  tbc->add_option("--out", tb->out, "Write the tuned parameters here (YAML)")->required();
  tbc->add_option("--methods", tb->methods,
                  "Only these methods (median, particle, eros-hough, alberico)");
  tbc->add_option("--miss-penalty", tb->miss_penalty_px,
                  "Error counted for an unanswered label (px)")
      ->check(CLI::Range(0.0, 10000.0))
      ->capture_default_str();
  tbc->add_option("--passes", tb->passes, "Coordinate-descent rounds")
      ->check(CLI::Range(1, 10))
      ->capture_default_str();
  tbc->add_flag("--json", tb->json, "Print JSON");
  tbc->add_flag("--quiet", tb->quiet, "No progress bar");
  tbc->callback([tb] { runTuneBaselines(*tb); });

  auto r = std::make_shared<RealCropsArgs>();
  auto* rc = eval.add_subcommand("real-crops", "A model on the real event crops of a ball");
  rc->add_option("--crops", r->crops, "Folder of the real crops (crops.bin, gt.csv)")
      ->required()
      ->check(CLI::ExistingDirectory);
  rc->add_option("--model", r->model, "Model trained with --sim-crops")->required();
  rc->add_option("--threshold", r->threshold, "Confidence threshold")->check(CLI::Range(0.0, 1.0));
  rc->add_option("--threads", r->threads, "Inference threads")->check(CLI::Range(1, 256));
  addBackendOption(rc, r->backend);
  addFlipAverageOption(rc, r->flip_average);
  rc->add_option("--per-crop", r->per_crop, "Write each crop's answer and centroid to this CSV");
  rc->add_option("--png", r->png,
                 "Picture of crops spread evenly over the set with their labels and the model's "
                 "answers");
  rc->add_option("--png-crops", r->png_crops, "Crops in the --png picture")
      ->check(CLI::Range(1, 60));
  rc->add_flag("--by-recording", r->by_recording,
               "Also per recording of the set: motion, offsets of the answers and centroids, and "
               "how smooth the labels are as a track");
  rc->add_flag("--json", r->json, "Print JSON");
  rc->callback([r] { runRealCrops(*r); });
}

void addBenchDetectCommand(CLI::App& bench) {
  auto a = std::make_shared<BenchDetArgs>();
  auto* c =
      bench.add_subcommand("detect", "Detector inference: ms per window, full frame and crops");
  c->add_option("--model", a->model, "Model file (default: an untrained network of --width)");
  c->add_option("--width", a->width, "Width multiplier without --model")
      ->check(CLI::Range(0.05, 2.0));
  c->add_option("--threads", a->threads, "Inference threads")->check(CLI::Range(1, 256));
  c->add_option("--backend", a->backend,
                "libtorch, opencv, or both (alternating in one run; their thread pools can slow "
                "each other, so time one alone too)")
      ->capture_default_str();
  c->add_option("--repeats", a->repeats, "Repetitions (scaled per case)")
      ->check(CLI::Range(1, 100000));
  c->add_flag("--json", a->json, "Print JSON");
  c->callback([a] { runBenchDetect(*a); });
}

}  // namespace rallies::cli
