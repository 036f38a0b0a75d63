#include "rallies/detect/stream.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <string>

#include "rallies/core/error.hpp"

namespace rallies::detect {

StreamDetector::StreamDetector(Detector& model, int width_px, int height_px, const StreamOptions& o)
    : model_(model),
      width_px_(width_px),
      height_px_(height_px),
      o_(o),
      window_(model.config().input.window_us) {
  const ModelConfig& mc = model.config();
  if (mc.in_channels != 2)
    throw Error("detect: a " + std::to_string(mc.in_channels) +
                "-channel model; event streams need the 2-channel surface model");
  const int m = mc.heads.multiple();
  if (o.crop_px < 0 || o.crop_px % m != 0)
    throw Error("detect: the crop must be 0 (whole sensor) or a multiple of " + std::to_string(m) +
                ", got " + std::to_string(o.crop_px));
  if (o.period_us <= 0) throw Error("detect: the period must be positive");
  if (width_px <= 0 || height_px <= 0) throw Error("detect: the sensor size must be positive");
  full_w_ = (width_px + m - 1) / m * m;
  full_h_ = (height_px + m - 1) / m * m;
}

void StreamDetector::accept(std::span<const Event> events) {
  if (events.empty() || done()) return;
  if (finished_) throw Error("detect: events after the end of the stream");
  window_.accept(events);  // checks the time order
  if (!started_) {
    started_ = true;
    first_event_us_ = events.front().t_us;
    // Window ends on one grid of the clock (multiples of the period plus the window), whatever
    // the start: cameras detected alike share their time stamps (rallies track groups by them).
    const TimeUs window = model_.config().input.window_us;
    t0_ = (events.front().t_us / o_.period_us + 1) * o_.period_us + window;
    if (o_.start_us > t0_) {
      const TimeUs k = (o_.start_us - window + o_.period_us - 1) / o_.period_us;  // rounded up
      t0_ = k * o_.period_us + window;
    }
    next_ = t0_;
    limit_ = o_.end_us;
    if (o_.duration_us >= 0)
      limit_ = limit_ >= 0 ? std::min(limit_, t0_ + o_.duration_us) : t0_ + o_.duration_us;
  }
  last_event_us_ = events.back().t_us;
  // Every event up to t has come once a later one has.
  runUpTo(last_event_us_ - 1);
  // Before the next window's end, the window follows the newest event, so that the events no
  // window will use (before a start asked for far into the stream) are let go.
  if (next_ > last_event_us_) window_.advanceTo(last_event_us_);
}

void StreamDetector::finish() {
  if (finished_) return;
  if (!started_) throw Error("detect: no events");
  const TimeUs t1 = limit_ >= 0 ? std::min(last_event_us_, limit_) : last_event_us_;
  if (res_.windows == 0 && t1 < t0_) {
    const auto sec = [](TimeUs t) { return std::to_string(double(t) * 1e-6); };
    throw Error("detect: no window in the requested time range (the events run from " +
                sec(first_event_us_) + " s to " + sec(last_event_us_) +
                " s; the first window would end at " + sec(t0_) + " s)");
  }
  runUpTo(last_event_us_);
  finished_ = true;
}

bool StreamDetector::done() const {
  return started_ && limit_ >= 0 && next_ > limit_;
}

void StreamDetector::runUpTo(TimeUs t_last) {
  if (limit_ >= 0) t_last = std::min(t_last, limit_);
  for (; next_ <= t_last; next_ += o_.period_us) runWindow(next_);
}

void StreamDetector::runWindow(TimeUs t) {
  const auto ev = window_.advanceTo(t);
  ++res_.windows;
  // A window without events has no ball to find: no inference (a gap in the stream, say a
  // damaged far-future time, costs a counter per window instead of a network pass).
  std::optional<Detection> found;
  if (ev.empty()) {
    ++res_.empty_windows;
  } else {
    found = infer(ev, t);
  }
  if (found) {
    res_.detections.push_back(*found);
    last_ = *found;
    have_last_ = true;
  } else if (have_last_ && t - last_.t_us > TimeUs(o_.lost_after_periods) * o_.period_us) {
    have_last_ = false;  // lost: search the whole sensor again
  }
}

std::optional<Detection> StreamDetector::infer(std::span<const Event> ev, TimeUs t) {
  InputSpec spec = model_.config().input;
  int x0 = 0, y0 = 0;
  if (o_.crop_px > 0 && have_last_) {
    // Around the last detection, moved by its velocity.
    const double dt_ms = double(t - last_.t_us) * 1e-3;
    spec.width_px = spec.height_px = o_.crop_px;
    x0 = cropOrigin(last_.x_px + last_.vx_px_per_ms * dt_ms, o_.crop_px, width_px_);
    y0 = cropOrigin(last_.y_px + last_.vy_px_per_ms * dt_ms, o_.crop_px, height_px_);
  } else {
    spec.width_px = full_w_;
    spec.height_px = full_h_;
    ++res_.full_frame_windows;
  }
  input_.assign(spec.size(), 0.0F);
  renderCrop(ev, t, spec, x0, y0, {}, input_);
  const Detector::Input in{input_, x0, y0, t};
  const auto s0 = std::chrono::steady_clock::now();
  const auto dets = model_.detect(std::span(&in, 1), spec.height_px, spec.width_px, o_.threshold);
  res_.inference_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
  if (dets[0].empty()) return std::nullopt;
  return dets[0].front();
}

StreamResult detectStream(Detector& model, std::span<const Event> events, int width_px,
                          int height_px, const StreamOptions& options,
                          const std::function<void(double)>& progress) {
  StreamDetector sd(model, width_px, height_px, options);
  if (events.empty()) throw Error("detect: no events");
  if (!progress) {
    sd.accept(events);
    sd.finish();
    return sd.result();
  }
  // In slices of one period, to report progress as the windows run.
  const TimeUs first = events.front().t_us, last = events.back().t_us;
  std::size_t i = 0;
  while (i < events.size() && !sd.done()) {
    // At least one event per slice, so that a gap in the stream cannot stall the loop.
    const TimeUs slice_end =
        std::max(std::max(sd.nextWindowEnd(), first) + options.period_us, events[i].t_us + 1);
    const auto it = std::lower_bound(events.begin() + std::ptrdiff_t(i), events.end(), slice_end,
                                     [](const Event& e, TimeUs t) { return e.t_us < t; });
    const auto j = std::size_t(it - events.begin());
    sd.accept(events.subspan(i, j - i));
    i = j;
    const TimeUs t0 = sd.firstWindowEnd();
    const TimeUs t1 = sd.lastWindowEnd() >= 0 ? std::min(sd.lastWindowEnd(), last) : last;
    progress(std::clamp(double(sd.nextWindowEnd() - t0) / double(std::max<TimeUs>(1, t1 - t0)), 0.0,
                        1.0));
  }
  sd.finish();
  progress(1.0);
  return sd.result();
}

}  // namespace rallies::detect
