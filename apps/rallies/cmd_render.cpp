// rallies render: an event frame of a recording's camera (or of a bare event file) at a time,
// with the true ball and, given a `rallies detect --json` file, the detector's answer drawn.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <optional>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/sim/frame_camera_sim.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::cli {
namespace {

struct RenderArgs {
  std::string dir;  // a recording folder or an event file
  std::string camera;
  std::string png;
  std::string detections;  // `rallies detect --json` output
  double time_s = -1;
  double window_ms = 5.0;
  bool window_given = false;     // --window-ms given (an event camera's option only)
  std::string geometry;          // a bare event file's sensor size when its header has none
  std::string evt21_byte_order;  // a bare EVT 2.1 file's byte order
};

/// A frame camera: the frame triggered at or just before the time, debayered.
void renderFrame(const RenderArgs& a, const sim::RecordingInfo& info,
                 const std::filesystem::path& file) {
  const io::Hdf5FrameReader reader(file);
  const double duration = double(info.end_us - info.start_us) * 1e-6;
  const double t = a.time_s < 0 ? 0.5 * duration : a.time_s;
  if (a.window_given)
    throw UsageError("--window-ms is for event cameras; " + a.camera + " is a frame camera");
  if (t > duration)
    throw Error(
        fmt::format("--time {:.6g} s is past the end of the recording ({:.6g} s)", t, duration));
  const TimeUs at = info.start_us + TimeUs(std::llround(t * 1e6));
  std::uint64_t k = reader.lowerBound(at);
  const auto& triggers = reader.triggerTimes();
  if (k >= reader.frameCount() || (triggers[k] > at && k > 0)) k = k > 0 ? k - 1 : 0;
  if (reader.frameCount() == 0) throw Error(file.string() + " holds no frames");
  const auto raw = reader.readFrame(k);
  const auto& fi = reader.info();
  const auto rgb = sim::debayerBilinear(raw, fi.width_px, fi.height_px, fi.bayer_pattern,
                                        fi.bit_depth, double(1 << fi.bit_depth) / 64.0);
  viz::Canvas c(fi.width_px, fi.height_px);
  for (int y = 0; y < fi.height_px; ++y) {
    for (int x = 0; x < fi.width_px; ++x) {
      const std::size_t i = 3 * (std::size_t(y) * fi.width_px + x);
      c.setPixel(x, y, {rgb[i], rgb[i + 1], rgb[i + 2]});
    }
  }
  c.text({10, 26},
         fmt::format("{}  frame {} triggered at t = {:.3f} s", a.camera, k,
                     double(triggers[k] - info.start_us) * 1e-6),
         {255, 255, 255}, 0.7, 2);
  c.savePng(a.png);
  std::cout << "wrote " << a.png << " (frame " << k << ")\n";
}

// The detection of `file` (`rallies detect --json`) nearest to t_us, if one lies within
// `max_dt_us` of it. Throws Error naming the file when it is not such a file, names another
// camera than `camera` (where known) or another sensor size than the picture's.
std::optional<detect::Detection> nearestDetection(const std::string& file,
                                                  const std::string& camera,
                                                  const SensorGeometry& sensor,
                                                  const std::string& input, TimeUs t_us,
                                                  TimeUs max_dt_us) {
  const DetectionsFile f = readDetectionsFile(file);
  if (!camera.empty() && f.camera != camera)
    throw Error(file + ": detections of camera " + f.camera + ", not " + camera);
  if (f.width_px > 0 && (f.width_px != sensor.width_px || f.height_px != sensor.height_px))
    throw Error(fmt::format("{}: detections on a {}x{} sensor, but {} is {}x{}", file, f.width_px,
                            f.height_px, input, sensor.width_px, sensor.height_px));
  if (std::filesystem::is_directory(input)) checkDetectionsOfRecording(f, file, input);
  std::optional<detect::Detection> best;
  for (const detect::Detection& d : f.detections) {
    if (std::llabs(d.t_us - t_us) > max_dt_us) continue;
    if (!best || std::llabs(d.t_us - t_us) < std::llabs(best->t_us - t_us)) best = d;
  }
  return best;
}

// The answer as a green circle with its velocity as a line over the next 5 ms.
std::string drawDetection(viz::Canvas& c, const std::optional<detect::Detection>& d, TimeUs t_us) {
  if (!d) return "  no detection within 5 ms";
  const viz::Color green{90, 230, 90};
  const Vec2 uv(d->x_px, d->y_px), v(d->vx_px_per_ms, d->vy_px_per_ms);
  c.circle(uv, d->r_px, green, 1);
  c.line(uv, uv + 5.0 * v, green, 1);
  return fmt::format("  detection {:+.1f} ms: ({:.1f}, {:.1f}) r {:.1f} px, conf {:.2f}",
                     1e-3 * double(d->t_us - t_us), d->x_px, d->y_px, d->r_px, d->confidence);
}

constexpr TimeUs kMaxDetectionDtUs = 5000;

// A square of `c` around `centre`, magnified, with a frame, in the top right corner: a ball is a
// few pixels of a megapixel picture.
void pasteMagnified(viz::Canvas& c, const Vec2& centre) {
  constexpr int kHalf = 24, kZoom = 4, kSide = 2 * kHalf * kZoom;
  if (c.width() < kSide + 20 || c.height() < kSide + 60) return;
  const int x0 = int(std::lround(centre.x())) - kHalf, y0 = int(std::lround(centre.y())) - kHalf;
  const viz::Canvas inset = c.magnified(x0, y0, 2 * kHalf, 2 * kHalf, kZoom, {30, 37, 52});
  const int left = c.width() - kSide - 10, top = 40;
  c.rect({double(x0), double(y0)}, {double(x0 + 2 * kHalf), double(y0 + 2 * kHalf)},
         {150, 150, 150}, 1);
  c.paste(inset, left, top);
  c.rect({double(left - 1), double(top - 1)}, {double(left + kSide), double(top + kSide)},
         {150, 150, 150}, 1);
  c.text({double(left), double(top + kSide + 16)},
         fmt::format("x{} around ({}, {})", kZoom, x0 + kHalf, y0 + kHalf), {200, 200, 200}, 0.45);
}

// Draws the detection (with --detections), the caption, the colours' key and a magnified view
// of the ball (the detection's, else the true one at `ball`), writes the PNG and says so.
// `camera`: the picture's camera, where known (a bare file may not name it).
void finish(viz::Canvas& c, const std::string& caption, const RenderArgs& a,
            const std::string& camera, std::size_t events, TimeUs t1,
            const std::optional<Vec2>& ball = std::nullopt) {
  const SensorGeometry sensor{c.width(), c.height()};
  const auto found = a.detections.empty() ? std::optional<detect::Detection>()
                                          : nearestDetection(a.detections, camera, sensor, a.dir,
                                                             t1, kMaxDetectionDtUs);
  const std::string det = a.detections.empty() ? std::string() : drawDetection(c, found, t1);
  const std::optional<Vec2> at = found ? std::optional(Vec2(found->x_px, found->y_px)) : ball;
  if (at) pasteMagnified(c, *at);
  c.text({10, 22}, caption + det, {220, 220, 220}, 0.55);
  std::string key = "white: ON events, blue: OFF events";
  if (ball) key += ", red: the true ball";
  if (!a.detections.empty()) key += ", green: the detection (its line: 5 ms of its velocity)";
  c.text({10, 44}, key, {200, 200, 200}, 0.45);
  c.savePng(a.png);
  std::cout << "wrote " << a.png << " (" << events << " events)" << det << "\n";
}

// A bare event file: times from its first event, the sensor's size from its header.
void runFile(const RenderArgs& a) {
  io::ReadOptions ro;
  ro.evt21_legacy = evt21ByteOrder(a.evt21_byte_order);
  checkEvt21ByteOrderApplies(a.evt21_byte_order, {a.dir});
  if (const auto g = geometryOption(a.geometry)) ro.geometry = *g;
  // The header's errors (no size, an unknown format) as they are; a camera named in it must be
  // the one asked for.
  const auto reader = io::openEventFile(a.dir, ro);
  const SensorGeometry g = reader->info().geometry;
  std::string camera = a.camera;  // the one asked for, else the one the header names
  if (const std::string named = reader->info().cameraName(); !named.empty()) {
    if (!a.camera.empty() && named != a.camera)
      throw Error(a.dir + " holds the events of camera '" + named + "', not of '" + a.camera + "'");
    camera = named;
  }
  // The file is read to its end to know its span: damage anywhere stops it.
  std::optional<TimeUs> first, last;
  try {
    io::EventChunk ch;
    while (reader->next(ch)) {
      if (ch.events.empty()) continue;
      if (!first) first = ch.events.front().t_us;
      last = ch.events.back().t_us;
    }
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (render reads the whole file; `rallies convert " + a.dir +
                " OUT.raw --skip-invalid` keeps what can be read)");
  }
  if (!first) throw Error(a.dir + ": no events");
  const double duration = double(*last - *first) * 1e-6;
  const double t = a.time_s < 0 ? 0.5 * duration : a.time_s;
  if (t > duration)
    throw Error(fmt::format(
        "--time {:.6g} s is past the file's last event ({:.6g} s after its first)", t, duration));
  const TimeUs t1 = *first + TimeUs(std::llround(t * 1e6));
  const TimeUs t0 = t1 - TimeUs(std::llround(a.window_ms * 1e3));
  const auto chunk = io::readEventTimeRange(a.dir, t0, t1 + 1, ro);
  viz::Canvas c(g.width_px, g.height_px, {30, 37, 52});
  for (const auto& e : chunk.events)
    c.setPixel(e.x, e.y, e.p ? viz::Color{255, 255, 255} : viz::Color{64, 126, 200});
  const std::string caption = fmt::format("{}  t = {} us  window {:.1f} ms  {} events",
                                          std::filesystem::path(a.dir).filename().string(), t1,
                                          a.window_ms, chunk.events.size());
  finish(c, caption, a, camera, chunk.events.size(), t1);
}

void run(const RenderArgs& a) {
  prepareOutputFile(a.png, "--png");
  if (!std::filesystem::is_directory(a.dir)) return runFile(a);
  if (a.camera.empty()) throw UsageError(a.dir + ": a recording folder needs --camera");
  if (!a.geometry.empty() || !a.evt21_byte_order.empty())
    throw UsageError(std::string(a.geometry.empty() ? "--evt21-byte-order" : "--geometry") +
                     " is for a bare event file; a recording's files say it themselves");
  const auto info = sim::readRecordingInfo(a.dir);
  for (const auto& [name, f] : info.frame_files) {
    if (name != a.camera) continue;
    if (!a.detections.empty())
      throw UsageError("--detections is for event cameras; " + name + " is a frame camera");
    return renderFrame(a, info, f);
  }
  std::filesystem::path file;
  for (const auto& [name, f] : info.event_files) {
    if (name == a.camera) file = f;
  }
  if (file.empty()) {
    std::string names;
    for (const auto& [name, f] : info.event_files) names += (names.empty() ? "" : ", ") + name;
    for (const auto& [name, f] : info.frame_files) names += (names.empty() ? "" : ", ") + name;
    throw Error("recording has no camera '" + a.camera + "' with data (cameras: " + names + ")");
  }
  const CameraModel& cam = info.rig.camera(a.camera);
  const double duration = double(info.end_us - info.start_us) * 1e-6;
  const double t = a.time_s < 0 ? 0.5 * duration : a.time_s;
  if (t > duration) {
    throw Error(
        fmt::format("--time {:.6g} s is past the end of the recording ({:.6g} s)", t, duration));
  }
  const TimeUs t1 = info.start_us + TimeUs(std::llround(t * 1e6));
  const TimeUs t0 = t1 - TimeUs(std::llround(a.window_ms * 1e3));
  const auto chunk = io::readEventTimeRange(file, t0, t1 + 1);
  // Prophesee's dark palette: background (30, 37, 52), ON white, OFF (64, 126, 200).
  viz::Canvas c(cam.width_px, cam.height_px, {30, 37, 52});
  for (const auto& e : chunk.events) {
    c.setPixel(e.x, e.y, e.p ? viz::Color{255, 255, 255} : viz::Color{64, 126, 200});
  }
  const std::filesystem::path truth = std::filesystem::path(a.dir) / "truth.h5";
  const io::Table view =
      std::filesystem::exists(truth) ? io::readTable(truth, "cameras/" + a.camera) : io::Table{};
  std::optional<Vec2> ball;
  if (view.rows() > 1) {
    const double dt = view.at(1, 0) - view.at(0, 0);
    const auto row = std::size_t(
        std::clamp(std::round((double(t1) - view.at(0, 0)) / dt), 0.0, double(view.rows() - 1)));
    if (view.at(row, view.column("in_image")) > 0.5) {
      ball = Vec2(view.at(row, view.column("u_px")), view.at(row, view.column("v_px")));
      c.circle(*ball, view.at(row, view.column("r_px")) + 2.0, {255, 90, 60}, 1);
    }
  }
  const std::string caption = fmt::format("{}  t = {:.3f} s  window {:.1f} ms  {} events", a.camera,
                                          t, a.window_ms, chunk.events.size());
  finish(c, caption, a, a.camera, chunk.events.size(), t1, ball);
}

}  // namespace

void addRenderCommand(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  auto* c = app.add_subcommand(
      "render",
      "Picture of a recording's camera (or of an event file): events with the true ball, and "
      "the detector's answer with --detections");
  c->add_option("DIR", a->dir, "Recording folder, or an event file (.raw, .dat, .hdf5, .h5)")
      ->required()
      ->check(CLI::ExistingPath);
  c->add_option("--camera", a->camera,
                "Camera name (required for a recording folder; for an event file, checked "
                "against the detections file's camera when given)");
  c->add_option("--time", a->time_s,
                "Seconds from the start (an event file: from its first event; default: the "
                "middle)")
      ->check(CLI::Range(0.0, 1e9));
  auto* window_opt =
      c->add_option("--window-ms", a->window_ms, "Event window before --time (event cameras)")
          ->check(CLI::Range(0.01, 1000.0))
          ->capture_default_str();
  c->add_option("--geometry", a->geometry,
                "Sensor size WxH of an event file whose header does not give it");
  addEvt21ByteOrderOption(c, a->evt21_byte_order);
  c->add_option("--png", a->png, "Output PNG")->check(pngName())->required();
  c->add_option("--detections", a->detections,
                "A `rallies detect --json` file of the camera: its detection nearest to the "
                "time (within 5 ms) is drawn in green, with its velocity over the next 5 ms")
      ->check(CLI::ExistingFile);
  c->callback([a, window_opt] {
    a->window_given = window_opt->count() > 0;
    run(*a);
  });
}

}  // namespace rallies::cli
