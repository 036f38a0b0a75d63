#pragma once
// The detector run over one camera's event stream (`rallies detect`): a window every
// `period_us`; the whole sensor until the ball is found, then a crop around the last detection
// moved by its image velocity, and the whole sensor again once the ball has been missed for
// longer than `lost_after_periods` periods.
//
// `StreamDetector` takes the events chunk by chunk, as a camera or a file reader delivers them
// (accept, then the windows those events complete are run), and holds only the events of the
// current window, so a recording of any length runs in bounded memory. `detectStream` runs it
// on events already in memory; both give the same detections for the same events, however they
// are cut into chunks.
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/detect/detection.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/repr/event_window.hpp"

namespace rallies::detect {

struct StreamOptions {
  TimeUs period_us = 2500;
  int crop_px = 0;  ///< 0: always the whole sensor; else a multiple of the model's largest stride
  double threshold = 0.1;
  int lost_after_periods = 4;
  /// First window end, rounded up to the grid of window ends (multiples of period_us plus the
  /// window); -1: the first grid point a period after the first event.
  TimeUs start_us = -1;
  TimeUs end_us = -1;       ///< last window end; -1: the last event
  TimeUs duration_us = -1;  ///< last window end at most this long after the first; -1: no limit
};

struct StreamResult {
  std::vector<Detection> detections;  ///< the best one of each window that has one
  std::size_t windows = 0;
  std::size_t empty_windows = 0;  ///< windows without any event: no inference, no detection
  std::size_t full_frame_windows = 0;
  double inference_s = 0;
};

class StreamDetector {
 public:
  /// Throws Error for a model of another input, a crop size that is not a multiple of the
  /// largest stride, or a period that is not positive. `model` must outlive this object.
  StreamDetector(Detector& model, int width_px, int height_px, const StreamOptions& options);

  /// Accepts the next events (time order, not before the last accepted: Error otherwise) and
  /// runs every window they complete: those ending before the newest event's time, up to the
  /// last window end asked for.
  void accept(std::span<const Event> events);
  /// The stream has ended: runs the remaining windows up to the last event (or the end asked
  /// for). Throws Error when no event came or no window lies in the requested time range.
  void finish();
  /// Whether every window asked for has run, so that later events change nothing.
  [[nodiscard]] bool done() const;
  /// The first window's end, once the first event has come (else -1).
  [[nodiscard]] TimeUs firstWindowEnd() const { return started_ ? t0_ : -1; }
  /// The end of the next window to run.
  [[nodiscard]] TimeUs nextWindowEnd() const { return next_; }
  /// The last window end asked for (end_us or start + duration), or -1 when it is the stream's
  /// last event.
  [[nodiscard]] TimeUs lastWindowEnd() const { return limit_; }
  /// The detections and counters so far.
  [[nodiscard]] const StreamResult& result() const { return res_; }
  /// How many events are held (those of the current window, and passed ones not yet compacted
  /// away): bounded by the window's content, whatever the stream's length or the start asked for.
  [[nodiscard]] std::size_t heldEvents() const { return window_.held(); }

 private:
  void runUpTo(TimeUs t_last);  // every window with end <= t_last (and <= limit_)
  void runWindow(TimeUs t);
  /// The network's best answer for the window `ev` ending at t (a crop around the last answer,
  /// or the full sensor); none below the threshold.
  std::optional<Detection> infer(std::span<const Event> ev, TimeUs t);

  Detector& model_;
  int width_px_, height_px_, full_w_, full_h_;
  StreamOptions o_;
  repr::EventWindow window_;
  bool started_ = false, finished_ = false;
  TimeUs t0_ = 0, next_ = 0, limit_ = -1, first_event_us_ = 0, last_event_us_ = 0;
  Detection last_;
  bool have_last_ = false;
  std::vector<float> input_;
  StreamResult res_;
};

/// Runs `model` (a 2-channel surface model) over time-ordered `events` of a sensor of
/// width x height pixels. `progress(fraction)` is called after each window. Throws Error for a
/// model of another input, a crop size that is not a multiple of the largest stride, no events,
/// or an empty time range.
StreamResult detectStream(Detector& model, std::span<const Event> events, int width_px,
                          int height_px, const StreamOptions& options,
                          const std::function<void(double)>& progress = {});

}  // namespace rallies::detect
