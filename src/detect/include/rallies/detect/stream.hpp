#pragma once
// The detector run over one camera's event stream (`rallies detect`): a window every
// `period_us`; the whole sensor until the ball is found, then a crop around the last detection
// moved by its image velocity, and the whole sensor again once the ball has been missed for
// longer than `lost_after_periods` periods.
#include <functional>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/detect/detection.hpp"
#include "rallies/detect/model.hpp"

namespace rallies::detect {

struct StreamOptions {
  TimeUs period_us = 2500;
  int crop_px = 0;  ///< 0: always the whole sensor; else a multiple of the model's largest stride
  double threshold = 0.1;
  int lost_after_periods = 4;
  TimeUs start_us = -1;  ///< first window end; -1: one period after the first event + the window
  TimeUs end_us = -1;    ///< last window end; -1: the last event
};

struct StreamResult {
  std::vector<Detection> detections;  ///< the best one of each window that has one
  std::size_t windows = 0;
  std::size_t full_frame_windows = 0;
  double inference_s = 0;
};

/// Runs `model` (a 2-channel surface model) over time-ordered `events` of a sensor of
/// width x height pixels. `progress(fraction)` is called after each window. Throws Error for a
/// model of another input, a crop size that is not a multiple of the largest stride, no events,
/// or an empty time range.
StreamResult detectStream(Detector& model, std::span<const Event> events, int width_px,
                          int height_px, const StreamOptions& options,
                          const std::function<void(double)>& progress = {});

}  // namespace rallies::detect
