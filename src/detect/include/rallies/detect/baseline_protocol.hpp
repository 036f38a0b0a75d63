#pragma once
// The paper's protocol for the prior methods (Table IV): a method is initialised once per
// trajectory (at its first visible label); the detection rate is the share of trajectories whose
// initialisation succeeds, and the errors (centre distance, px) and circle IoU count only the
// successful trajectories, at their label times. See docs/baselines.md.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/detect/baseline.hpp"

namespace rallies::detect {

/// The true ball at a label time.
struct TruthSample {
  TimeUs t_us = 0;
  double x_px = 0, y_px = 0, r_px = 0;
  bool visible = false;
};

/// A method's run over one trajectory: whether its initialisation succeeded, and its output at
/// each label time (same length as the trajectory's truth; none where it gave no ball).
struct TrajectoryResult {
  bool initialised = false;
  std::vector<std::optional<Detection>> outputs;
};

struct ProtocolScores {
  std::size_t trajectories = 0;
  std::size_t initialised = 0;
  double detection_rate = 0;  ///< initialised / trajectories (0 without trajectories)
  std::size_t scored = 0;     ///< visible labels of initialised trajectories with an output
  std::size_t missed = 0;     ///< visible labels of initialised trajectories without output
  double error_mean_px = 0;   ///< centre distance over the scored labels (0 when none)
  double error_std_px = 0;    ///< population standard deviation
  double iou_mean = 0;        ///< circle IoU over the scored labels
  double iou_std = 0;
};

/// Scores results against truth (one truth sequence per result; sizes must match: Error).
/// Labels that are not visible, and labels before the first visible one, are not scored.
ProtocolScores scoreBaselines(std::span<const std::vector<TruthSample>> truth,
                              std::span<const TrajectoryResult> results);

struct ProtocolConfig {
  /// Initialisation gets the events of (t0 - init_window, t0], t0 = the first visible label.
  TimeUs init_window_us = 5000;
  /// Initialise with the true ball as the hint (the paper does for Alberico et al.); otherwise
  /// the method's own full-sensor initialisation.
  bool hint_from_truth = false;
  /// Place the RoI at the true position before each generate where the label is visible, for
  /// methods whose RoI is placed from outside (Alberico et al.).
  bool roi_from_truth = true;
  /// The convention of the truth's coordinates. The methods work on the events' pixel indices
  /// (PixelConvention::Index); with projected truth (a recording's, pixel centres at c + 0.5)
  /// the hint and the RoI are moved by -0.5 px into the methods' convention and the outputs by
  /// +0.5 px into the truth's, so that a method that finds the ball's events' centre exactly
  /// scores 0.
  PixelConvention truth_pixels = PixelConvention::Projected;
};

/// Runs `tracker` over one trajectory: initialise at the first visible label t0 and generate
/// there, then accept the events up to each later label time and generate there. `events` in
/// time order. The outputs are in the truth's convention (config.truth_pixels).
TrajectoryResult runTrajectory(BaselineTracker& tracker, std::span<const Event> events,
                               std::span<const TruthSample> truth, const ProtocolConfig& config);

}  // namespace rallies::detect
