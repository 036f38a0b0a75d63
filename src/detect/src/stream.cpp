#include "rallies/detect/stream.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "rallies/core/error.hpp"
#include "rallies/repr/event_window.hpp"

namespace rallies::detect {

StreamResult detectStream(Detector& model, std::span<const Event> events, int width_px,
                          int height_px, const StreamOptions& o,
                          const std::function<void(double)>& progress) {
  const ModelConfig& mc = model.config();
  if (mc.in_channels != 2)
    throw Error("detect: a " + std::to_string(mc.in_channels) +
                "-channel model; event streams need the 2-channel surface model");
  const int m = mc.heads.multiple();
  if (o.crop_px < 0 || o.crop_px % m != 0)
    throw Error("detect: the crop must be 0 (whole sensor) or a multiple of " + std::to_string(m) +
                ", got " + std::to_string(o.crop_px));
  if (o.period_us <= 0) throw Error("detect: the period must be positive");
  if (events.empty()) throw Error("detect: no events");
  const int FW = (width_px + m - 1) / m * m, FH = (height_px + m - 1) / m * m;
  TimeUs t0 = (events.front().t_us / o.period_us + 1) * o.period_us + mc.input.window_us;
  TimeUs t1 = events.back().t_us;
  if (o.start_us >= 0) t0 = std::max(t0, o.start_us);
  if (o.end_us >= 0) t1 = std::min(t1, o.end_us);
  if (t1 < t0) throw Error("detect: no window in the requested time range");
  repr::EventWindow window(mc.input.window_us);
  window.accept(events);
  StreamResult res;
  Detection last;
  bool have_last = false;
  std::vector<float> input;
  for (TimeUs t = t0; t <= t1; t += o.period_us) {
    const auto ev = window.advanceTo(t);
    InputSpec spec = mc.input;
    int x0 = 0, y0 = 0;
    if (o.crop_px > 0 && have_last) {
      // Around the last detection, moved by its velocity.
      const double dt_ms = double(t - last.t_us) * 1e-3;
      spec.width_px = spec.height_px = o.crop_px;
      x0 = cropOrigin(last.x_px + last.vx_px_per_ms * dt_ms, o.crop_px, width_px);
      y0 = cropOrigin(last.y_px + last.vy_px_per_ms * dt_ms, o.crop_px, height_px);
    } else {
      spec.width_px = FW;
      spec.height_px = FH;
      ++res.full_frame_windows;
    }
    input.assign(spec.size(), 0.0F);
    renderCrop(ev, t, spec, x0, y0, {}, input);
    const Detector::Input in{input, x0, y0, t};
    const auto s0 = std::chrono::steady_clock::now();
    const auto dets = model.detect(std::span(&in, 1), spec.height_px, spec.width_px, o.threshold);
    res.inference_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
    ++res.windows;
    if (!dets[0].empty()) {
      res.detections.push_back(dets[0].front());
      last = dets[0].front();
      have_last = true;
    } else if (have_last && t - last.t_us > TimeUs(o.lost_after_periods) * o.period_us) {
      have_last = false;  // lost: search the whole sensor again
    }
    if (progress) progress(double(t - t0) / double(std::max<TimeUs>(1, t1 - t0)));
  }
  return res;
}

}  // namespace rallies::detect
