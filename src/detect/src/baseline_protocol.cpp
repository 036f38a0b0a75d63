#include "rallies/detect/baseline_protocol.hpp"

#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::detect {
namespace {

std::optional<std::size_t> firstVisible(std::span<const TruthSample> truth) {
  for (std::size_t i = 0; i < truth.size(); ++i)
    if (truth[i].visible) return i;
  return std::nullopt;
}

}  // namespace

ProtocolScores scoreBaselines(std::span<const std::vector<TruthSample>> truth,
                              std::span<const TrajectoryResult> results) {
  if (truth.size() != results.size())
    throw Error("baseline scores: " + std::to_string(truth.size()) + " trajectories but " +
                std::to_string(results.size()) + " results");
  ProtocolScores s;
  s.trajectories = truth.size();
  double se = 0, se2 = 0, si = 0, si2 = 0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const auto& tr = truth[k];
    const auto& res = results[k];
    if (res.outputs.size() != tr.size())
      throw Error("baseline scores: trajectory " + std::to_string(k) + " has " +
                  std::to_string(tr.size()) + " labels but " + std::to_string(res.outputs.size()) +
                  " outputs");
    if (!res.initialised) continue;
    ++s.initialised;
    const auto first = firstVisible(tr);
    if (!first) continue;
    for (std::size_t i = *first; i < tr.size(); ++i) {
      if (!tr[i].visible) continue;
      const auto& out = res.outputs[i];
      if (!out) {
        ++s.missed;
        continue;
      }
      const double e = std::hypot(out->x_px - tr[i].x_px, out->y_px - tr[i].y_px);
      const double iou =
          circleIoU(out->x_px, out->y_px, out->r_px, tr[i].x_px, tr[i].y_px, tr[i].r_px);
      ++s.scored;
      se += e;
      se2 += e * e;
      si += iou;
      si2 += iou * iou;
    }
  }
  if (s.trajectories > 0) s.detection_rate = double(s.initialised) / double(s.trajectories);
  if (s.scored > 0) {
    const double n = double(s.scored);
    s.error_mean_px = se / n;
    s.error_std_px = std::sqrt(std::max(0.0, se2 / n - s.error_mean_px * s.error_mean_px));
    s.iou_mean = si / n;
    s.iou_std = std::sqrt(std::max(0.0, si2 / n - s.iou_mean * s.iou_mean));
  }
  return s;
}

TrajectoryResult runTrajectory(BaselineTracker& tracker, std::span<const Event> events,
                               std::span<const TruthSample> truth, const ProtocolConfig& config) {
  TrajectoryResult res;
  res.outputs.assign(truth.size(), std::nullopt);
  const auto first = firstVisible(truth);
  if (!first) return res;
  const TruthSample& t0 = truth[*first];
  const auto byTime = [](const Event& e, TimeUs t) { return e.t_us <= t; };
  // Events of (t0 - window, t0].
  const auto begin = std::partition_point(events.begin(), events.end(), [&](const Event& e) {
    return e.t_us <= t0.t_us - config.init_window_us;
  });
  auto end = std::partition_point(events.begin(), events.end(),
                                  [&](const Event& e) { return byTime(e, t0.t_us); });
  // The methods' positions are pixel indices; the truth's may be pixel centres.
  const double half = pixelOffsetPx(config.truth_pixels);
  const auto toTruth = [&](std::optional<Detection> d) {
    if (d) {
      d->x_px += half;
      d->y_px += half;
    }
    return d;
  };
  const Detection hint{t0.t_us, t0.x_px - half, t0.y_px - half, t0.r_px, 0, 0, 1};
  res.initialised = tracker.initialise(
      events.subspan(std::size_t(begin - events.begin()), std::size_t(end - begin)), t0.t_us,
      config.hint_from_truth ? &hint : nullptr);
  if (!res.initialised) return res;
  if (config.roi_from_truth && tracker.roiFromOutside())
    tracker.placeRoi(t0.x_px - half, t0.y_px - half);
  res.outputs[*first] = toTruth(tracker.generate(t0.t_us));
  for (std::size_t i = *first + 1; i < truth.size(); ++i) {
    const auto next = std::partition_point(
        end, events.end(), [&](const Event& e) { return byTime(e, truth[i].t_us); });
    tracker.accept(events.subspan(std::size_t(end - events.begin()), std::size_t(next - end)));
    end = next;
    if (config.roi_from_truth && tracker.roiFromOutside() && truth[i].visible)
      tracker.placeRoi(truth[i].x_px - half, truth[i].y_px - half);
    res.outputs[i] = toTruth(tracker.generate(truth[i].t_us));
  }
  return res;
}

}  // namespace rallies::detect
