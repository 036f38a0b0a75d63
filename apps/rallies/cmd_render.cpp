// rallies render: an event frame of a recording's camera at a time, with the true ball drawn.
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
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
  std::string dir;
  std::string camera;
  std::string png;
  double time_s = -1;
  double window_ms = 5.0;
};

/// A frame camera: the frame triggered at or just before the time, debayered.
void renderFrame(const RenderArgs& a, const sim::RecordingInfo& info,
                 const std::filesystem::path& file) {
  const io::Hdf5FrameReader reader(file);
  const double duration = double(info.end_us - info.start_us) * 1e-6;
  const double t = a.time_s < 0 ? 0.5 * duration : a.time_s;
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

void run(const RenderArgs& a) {
  const auto info = sim::readRecordingInfo(a.dir);
  for (const auto& [name, f] : info.frame_files) {
    if (name == a.camera) return renderFrame(a, info, f);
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
        fmt::format("--time {:.3f} s is past the end of the recording ({:.3f} s)", t, duration));
  }
  const TimeUs t1 = info.start_us + TimeUs(std::llround(t * 1e6));
  const TimeUs t0 = t1 - TimeUs(std::llround(a.window_ms * 1e3));
  const auto chunk = io::readEventTimeRange(file, t0, t1 + 1);
  // Prophesee's dark palette: background (30, 37, 52), ON white, OFF (64, 126, 200).
  viz::Canvas c(cam.width_px, cam.height_px, {30, 37, 52});
  for (const auto& e : chunk.events) {
    c.setPixel(e.x, e.y, e.p ? viz::Color{255, 255, 255} : viz::Color{64, 126, 200});
  }
  const io::Table view =
      io::readTable(std::filesystem::path(a.dir) / "truth.h5", "cameras/" + a.camera);
  if (view.rows() > 0) {
    const double dt = view.at(1, 0) - view.at(0, 0);
    const auto row = std::size_t(
        std::clamp(std::round((double(t1) - view.at(0, 0)) / dt), 0.0, double(view.rows() - 1)));
    if (view.at(row, view.column("in_image")) > 0.5) {
      const Vec2 uv(view.at(row, view.column("u_px")), view.at(row, view.column("v_px")));
      c.circle(uv, view.at(row, view.column("r_px")) + 2.0, {255, 90, 60}, 1);
    }
  }
  c.text({10, 22},
         fmt::format("{}  t = {:.3f} s  window {:.1f} ms  {} events", a.camera, t, a.window_ms,
                     chunk.events.size()),
         {220, 220, 220}, 0.55);
  c.savePng(a.png);
  std::cout << "wrote " << a.png << " (" << chunk.events.size() << " events)\n";
}

}  // namespace

void addRenderCommand(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  auto* c =
      app.add_subcommand("render", "Picture of a recording's camera: events with the true ball");
  c->add_option("DIR", a->dir, "Recording folder")->required()->check(CLI::ExistingDirectory);
  c->add_option("--camera", a->camera, "Camera name")->required();
  c->add_option("--time", a->time_s, "Seconds from the start (default: the middle)");
  c->add_option("--window-ms", a->window_ms, "Event window before --time")
      ->check(CLI::Range(0.01, 1000.0))
      ->capture_default_str();
  c->add_option("--png", a->png, "Output PNG")->required();
  c->callback([a] { run(*a); });
}

}  // namespace rallies::cli
