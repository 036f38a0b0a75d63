// rallies detect, rallies bench detect: running the learned detector; loading models for the
// commands that run one.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "model_loading.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/detect/stream.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/raw_header.hpp"
#include "rallies/repr/event_window.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {
namespace fs = std::filesystem;

namespace {

// ------------------------------------------------------------------------------------------
// detect

struct DetectArgs {
  bool flip_average = false;
  std::string recording;  // a recording folder or one event file
  std::string model;
  std::string camera;
  std::string geometry;          // WxH, for event files whose header does not give it
  std::string evt21_byte_order;  // "", normal or legacy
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
  std::string recording_id;  // sim::recordingId of a recording folder; empty for a bare file
};

DetectInput openDetectInput(const DetectArgs& a) {
  DetectInput in;
  fs::path file = a.recording;
  io::ReadOptions ro;
  ro.skip_invalid = a.skip_invalid;
  ro.evt21_legacy = evt21ByteOrder(a.evt21_byte_order);
  if (fs::is_directory(a.recording)) {
    if (a.camera.empty())
      throw UsageError(a.recording +
                       ": a recording folder needs --camera (one of its event cameras)");
    if (!a.geometry.empty())
      throw UsageError(
          "--geometry is for a bare event file; a recording's rig gives the sensor's size");
    const sim::RecordingInfo info = sim::readRecordingInfo(a.recording, sim::FrameFiles::Optional);
    file = sim::eventFile(info, a.camera);
    const CameraModel& cam = info.rig.camera(a.camera);
    in.width_px = cam.width_px;
    in.height_px = cam.height_px;
    in.camera = a.camera;
    in.recording_id = sim::recordingId(a.recording);
  } else {
    if (const auto g = geometryOption(a.geometry)) ro.geometry = *g;
    in.camera = a.camera.empty() ? file.stem().string() : a.camera;
  }
  checkEvt21ByteOrderApplies(a.evt21_byte_order, {file});
  in.reader = io::openEventFile(file, ro);
  // A bare file whose header names its camera (the simulator's and rallies convert's files do):
  // that camera, and --camera may not name another (render and import check the same).
  if (const std::string named = in.reader->info().cameraName();
      !named.empty() && !fs::is_directory(a.recording)) {
    if (!a.camera.empty() && named != a.camera)
      throw Error(a.recording + " holds the events of camera '" + named + "', not of '" + a.camera +
                  "'");
    in.camera = named;
  }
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
  if (a.crop > std::min(cam.width_px, cam.height_px))
    throw UsageError(
        fmt::format("--crop {} is larger than camera {}'s {}x{} sensor (0 runs the full frame)",
                    a.crop, cam.camera, cam.width_px, cam.height_px));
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
  // Windows without events get no inference: the time per window is over those that had it.
  const std::size_t inferred = windows - r.empty_windows;
  const double infer_s = r.inference_s;
  if (r.empty_windows > 0)
    std::cerr << fmt::format(
        "note: {} of the {} windows hold no event (a gap in the stream: a damaged time?); they "
        "have no detection\n",
        r.empty_windows, windows);
  nlohmann::json j{
      {"recording", a.recording},
      {"recording_id",
       cam.recording_id.empty() ? nlohmann::json(nullptr) : nlohmann::json(cam.recording_id)},
      {"camera", cam.camera},
      {"format", io::formatName(reader.info().format)},
      {"sensor", {cam.width_px, cam.height_px}},
      {"events_read", stats.events},
      {"skipped_invalid", stats.skipped()},
      {"model", a.model},
      {"backend", a.backend},
      {"flip_average", a.flip_average},
      {"windows", windows},
      {"empty_windows", r.empty_windows},
      {"full_frame_windows", full},
      {"period_us", a.period_us},
      {"crop_px", a.crop > 0 ? nlohmann::json(a.crop) : nlohmann::json(nullptr)},
      {"start_s", a.start_s >= 0 ? nlohmann::json(a.start_s) : nlohmann::json(nullptr)},
      {"duration_s", a.duration_s >= 0 ? nlohmann::json(a.duration_s) : nlohmann::json(nullptr)},
      {"threads", a.threads},
      {"threshold", a.threshold},
      {"inference_ms_per_window",
       jsonIf(inferred > 0, 1e3 * infer_s / double(std::max<std::size_t>(inferred, 1)))}};
  j["detections"] = nlohmann::json::array();
  for (const auto& d : found) j["detections"].push_back(detectionJson(d));
  if (a.json) {
    emitJson(j);
    return;
  }
  std::cout << fmt::format(
      "{} windows ({} full frame), {} with a ball, {} ms per window\n", windows, full, found.size(),
      inferred ? fmt::format("{:.1f}", 1e3 * infer_s / double(inferred)) : "-");
  // A sample of about ten rows, evenly spread; --json gives them all.
  const std::size_t step = std::max<std::size_t>(1, found.size() / 10);
  if (step > 1)
    std::cout << fmt::format("{} of the {} detections, one in {} (--json lists them all):\n",
                             (found.size() + step - 1) / step, found.size(), step);
  Table t({"t (us)", "x (px)", "y (px)", "r (px)", "v (px/ms)", "confidence"});
  for (std::size_t i = 0; i < found.size(); i += step) {
    const auto& d = found[i];
    t.row({std::to_string(d.t_us), fmt::format("{:.1f}", d.x_px), fmt::format("{:.1f}", d.y_px),
           fmt::format("{:.1f}", d.r_px),
           fmt::format("({:+.2f}, {:+.2f})", d.vx_px_per_ms, d.vy_px_per_ms),
           fmt::format("{:.2f}", d.confidence)});
  }
  std::cout << t.str();
}

// ------------------------------------------------------------------------------------------
// bench detect

struct BenchDetArgs {
  std::string model;
  double width = 0.25;
  int threads = 2;
  int repeats = 20;
  std::string backend = "opencv";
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
                   {"backend", a.backend},
                   {"repeats", a.repeats},
                   {"rounds", 3},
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
  std::cout << fmt::format("{}, width {}, {} thread{} (fastest of three rounds{})\n",
                           a.model.empty() ? std::string("untrained network") : a.model,
                           model->config().width, a.threads, a.threads == 1 ? "" : "s",
                           backends.size() > 1
                               ? ", the backends alternating: their thread pools slow each "
                                 "other, time each alone for figures"
                               : "")
            << t.str();
}

}  // namespace

void addDetectCommand(CLI::App& app) {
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
                 "name written in the output (default: the camera its header names, else the "
                 "file's name without extension; a header's camera may not be renamed)");
  dc->add_option("--geometry", da->geometry,
                 "Sensor size WxH for an event file whose header does not give it");
  addEvt21ByteOrderOption(dc, da->evt21_byte_order);
  dc->add_flag("--skip-invalid", da->skip_invalid,
               "Skip and count invalid words and events of the event file instead of failing");
  dc->add_option("--period-us", da->period_us, "Window end spacing (us; 2500 = 400 Hz)")
      ->check(CLI::Range(100, 1000000))
      ->capture_default_str();
  dc->add_option("--crop", da->crop,
                 "Crop size (px, a multiple of 16) around the last detection moved by its "
                 "velocity; 0: full frames only (a lost ball is searched in the full frame)")
      ->check(CLI::Range(0, 2048))
      ->check(CLI::Validator(
          [](std::string& t) -> std::string {
            int v = 1;
            try {
              v = std::stoi(t);
            } catch (const std::exception&) {
            }
            return v % 16 == 0 ? "" : "must be 0 or a multiple of 16, got " + t;
          },
          "MULTIPLE OF 16"))
      ->capture_default_str();
  addThresholdOption(dc, da->threshold);
  addThreadsOption(dc, da->threads);
  dc->add_option("--backend", da->backend,
                 "Inference backend: opencv (OpenCV DNN, the faster here for crops and on one "
                 "thread) or libtorch (the faster here for full frames on two threads; "
                 "docs/benchmarks.md)")
      ->check(CLI::IsMember({"libtorch", "opencv"}))
      ->capture_default_str();
  dc->add_option("--start", da->start_s, "First window end (s, on the events' clock)")
      ->check(CLI::Range(0.0, 4e12));  // absolute (Unix-epoch) times of a camera's file fit
  dc->add_option("--duration", da->duration_s,
                 "Seconds to process after the first window end (0: that window only)")
      ->check(CLI::Range(0.0, 1e6));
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

void addThresholdOption(CLI::App* command, double& threshold) {
  command->add_option("--threshold", threshold, "Confidence threshold")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
}

void addThreadsOption(CLI::App* command, int& threads, const std::string& what) {
  command->add_option("--threads", threads, what)->check(CLI::Range(1, 256))->capture_default_str();
}

void addBackendOption(CLI::App* command, std::string& backend) {
  command
      ->add_option("--backend", backend,
                   "Inference backend: libtorch or opencv (OpenCV DNN on the same weights; the "
                   "faster here for crops, docs/benchmarks.md)")
      ->check(CLI::IsMember({"libtorch", "opencv"}))
      ->capture_default_str();
}

// A model of the real crops' representation (1 ms binary occupancy, one channel); Error for any
// other.
detect::Detector loadRealCropsModel(const std::string& file, const std::string& backend,
                                    int threads, bool flip_average) {
  detect::Detector model = loadModel(file, backend, threads, flip_average);
  const auto& in = model.config().input;
  if (in.channels != 1 || in.window_us != 1000)
    throw Error(file +
                ": the real crops need a model of their representation (1 ms binary "
                "occupancy, one channel; `rallies train --sim-crops N`)");
  return model;
}

void addBenchDetectCommand(CLI::App& bench) {
  auto a = std::make_shared<BenchDetArgs>();
  auto* c =
      bench.add_subcommand("detect", "Detector inference: ms per window, full frame and crops");
  c->add_option("--model", a->model, "Model file (default: an untrained network of --width)");
  auto* width_opt = c->add_option("--width", a->width, "Width multiplier without --model")
                        ->check(CLI::Range(0.05, 2.0))
                        ->capture_default_str();
  addThreadsOption(c, a->threads);
  c->add_option("--backend", a->backend,
                "libtorch, opencv (the default, as rallies detect's), or both (alternating in one "
                "run to compare them; their thread pools slow each other, so time each alone for "
                "figures)")
      ->check(CLI::IsMember({"libtorch", "opencv", "both"}))
      ->capture_default_str();
  c->add_option("--repeats", a->repeats, "Repetitions (scaled per case)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  c->add_flag("--json", a->json, "Print JSON");
  c->callback([a, width_opt] {
    if (!a->model.empty() && width_opt->count() > 0)
      throw UsageError("--width is for the untrained network; --model has its own");
    runBenchDetect(*a);
  });
}

}  // namespace rallies::cli
