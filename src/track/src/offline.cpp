#include "rallies/track/offline.hpp"

#include "rallies/core/error.hpp"

namespace rallies::track {

std::vector<TrackPoint> trackDetections(std::span<const CameraModel> cameras,
                                        std::span<const TimedDetections> steps,
                                        const physics::Environment& env,
                                        const OfflineTrackConfig& cfg) {
  if (cameras.size() < 2) throw Error("tracking needs at least two cameras");
  BallTracker tracker(env, cfg.tracker);
  std::vector<TrackPoint> out;
  out.reserve(steps.size());
  double last_t = -1e300;
  double last_measured_t = -1e300;
  for (const TimedDetections& step : steps) {
    if (step.t_s < last_t) throw Error("tracking: detections out of time order");
    last_t = step.t_s;
    for (const auto& d : step.detections)
      if (d.camera >= cameras.size()) throw Error("tracking: detection of an unknown camera");
    // Gate against the current estimate moved on to this step's time.
    std::optional<GatePrediction> gate;
    if (tracker.estimate()) {
      // The filter's prediction (state and covariance, with the process noise of the interval),
      // on a copy so that the tracker's own update predicts from where it is.
      BallEkf ahead = tracker.filter();
      ahead.predict(step.t_s);
      GatePrediction g;
      g.p_m = ahead.estimate().state.p_m;
      g.cov_m2 = ahead.estimate().cov.topLeftCorner<3, 3>() +
                 Mat3::Identity() * cfg.gate_floor_m * cfg.gate_floor_m;
      gate = g;
    }
    TrackPoint tp;
    tp.t_s = step.t_s;
    Association a = associate(cameras, step.detections, step.t_s, gate, cfg.association);
    if (!a.measurement && gate && a.gated_out > 0 &&
        step.t_s - last_measured_t > cfg.ungated_after_s)
      a = associate(cameras, step.detections, step.t_s, std::nullopt, cfg.association);
    if (a.measurement) {
      tp.measurement = a.measurement;
      tp.velocity_dropped = a.velocity_dropped;
      tp.accepted = tracker.accept(*a.measurement);
      // Only a measurement the tracker kept restarts the wait for the ungated association: while
      // it rejects them (after a hit, a new flight), each step associates without the gate, so
      // that its run of rejections reaches a new segment in a few steps.
      if (tp.accepted != Accepted::Gated) last_measured_t = step.t_s;
    }
    tp.estimate = tracker.estimate();
    // A step without an update: the estimate moved on to the step's time (on a copy, so that the
    // next update predicts from the filter's own time), not the last update's.
    if (tp.estimate && tp.estimate->t_s < step.t_s) {
      BallEkf ahead = tracker.filter();
      ahead.predict(step.t_s);
      tp.estimate = ahead.estimate();
    }
    tp.segment = tracker.segments();
    if (tp.estimate) {
      const auto b = predictBounce(tracker.filter().propagator(), *tp.estimate,
                                   cfg.bounce_horizon_s, cfg.tracker.ekf);
      if (b.found) tp.bounce = b;
    }
    out.push_back(std::move(tp));
  }
  return out;
}

}  // namespace rallies::track
