#pragma once
// Drives an EventSensor with the rendered lab over a rally: the players and rackets are rendered
// every `player_step_us` (every `player_slow_step_us` while they move less than
// `player_slow_px_per_step` in the image in that time) inside the screen rectangles they cover,
// where only slowly moving parts are, at the slow period also through the faster steps, the
// ball in sub-steps short enough that its image moves at most `ball_max_px_per_step` between two
// renders, noise is added per millisecond, and the 200 Hz frame trigger is recorded as trigger
// events. Rendering is restricted to what moves, so the static background costs nothing per step.
#include <functional>
#include <memory>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/sim/event_sensor.hpp"
#include "rallies/sim/render.hpp"

namespace rallies::sim {

struct EventCameraSimOptions {
  TimeUs player_step_us = 1000;  ///< render period of players and rackets
  /// While no moving thing but the ball moves more than `player_slow_px_per_step` in the image
  /// over this longer period, it is the render period (players between strokes); equal to
  /// player_step_us: always player_step_us.
  TimeUs player_slow_step_us = 2000;
  double player_slow_px_per_step = 2.0;
  /// Slow tiles: the 16 x 16 pixel tiles that only slowly moving things touch (each moving at
  /// most `player_slow_px_per_step` in the image over `player_slow_step_us`: a player's legs and
  /// head while the arm swings) are rendered at the slow period also through the steps at
  /// player_step_us, and those that only still things touch (at most `still_px` over twice the
  /// slow period) at twice it. false: every marked tile at every step (the recordings made before
  /// slow tiles).
  bool slow_tiles = true;
  double still_px = 0.5;
  double ball_max_px_per_step = 0.5;  ///< ball image motion per sub-step
  TimeUs ball_min_step_us = 10;
  /// Regions keep being rendered this long after an object left (at least 8 time constants of
  /// the sensor's low-pass).
  TimeUs trailing_us = 3000;
  double trigger_rate_hz = 200.0;     ///< frame trigger recorded as trigger events (0 = none)
  TimeUs trigger_pulse_us = 100;      ///< rising edge at the trigger time, falling edge after this
  TimeUs reorder_window_us = 500000;  ///< late events within this are put back in order
};

struct EventCameraSimStats {
  std::uint64_t renders = 0;          ///< region renders
  std::uint64_t rendered_pixels = 0;  ///< pixels rendered in total
  std::uint64_t ball_substeps = 0;
  std::uint64_t steps = 0;       ///< full steps (players and rackets rendered)
  std::uint64_t slow_steps = 0;  ///< of which at the slow period
  /// Events the sensor produced more than `reorder_window_us` behind ones already output: they
  /// are dropped (and counted) so that the stream stays time-ordered. Expected to be 0; a pixel
  /// left unrendered while its low-pass was still settling produces them.
  std::uint64_t late_dropped = 0;
};

struct EventCameraRecording {
  std::vector<Event> events;  ///< time-ordered
  std::vector<TriggerEvent> triggers;
  EventSensorStats sensor;
  EventCameraSimStats sim;
};

/// Simulates one event camera over [t0_us, t1_us) of the scene (times on the rig's clock: seconds
/// of the rally times 1e6).
EventCameraRecording simulateEventCamera(const CameraRenderer& renderer, const DynamicScene& scene,
                                         const EventSensorConfig& sensor_config, std::uint64_t seed,
                                         TimeUs t0_us, TimeUs t1_us,
                                         const EventCameraSimOptions& options = {});

/// simulateEventCamera in pieces: the same steps, advanced as far as the caller asks, so that
/// several cameras can share fewer threads (simulateEventCameras). However the span is cut, the
/// events are the same. The renderer and the scene must outlive it.
class EventCameraSimulation {
 public:
  EventCameraSimulation(const CameraRenderer& renderer, const DynamicScene& scene,
                        const EventSensorConfig& sensor_config, std::uint64_t seed, TimeUs t0_us,
                        TimeUs t1_us, const EventCameraSimOptions& options = {});
  ~EventCameraSimulation();
  EventCameraSimulation(EventCameraSimulation&&) noexcept;
  EventCameraSimulation& operator=(EventCameraSimulation&&) noexcept;

  [[nodiscard]] TimeUs time() const;  ///< simulated up to here
  [[nodiscard]] bool done() const;    ///< time() has reached t1_us
  /// The share of the span simulated, in [0, 1].
  [[nodiscard]] double doneFraction() const;
  /// Whole steps until time() >= t_us or the end (steps are player_step_us or
  /// player_slow_step_us long, so time() may pass t_us).
  void advanceTo(TimeUs t_us);
  /// Simulates what is left, drains the sensor and hands over the recording; call once.
  EventCameraRecording finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// simulateEventCameras's default piece of simulated time per camera (us).
inline constexpr TimeUs kCameraChunkUs = 100000;

/// Simulates `n` event cameras over the same span on `threads` threads: camera k is made by
/// make(k) (on a worker thread, when first needed), advanced `chunk_us` of simulated time at a
/// time, the one furthest behind first, and handed to finished(k, recording) on the thread that
/// completes it. `other_jobs` (say, frame cameras) run first, the cameras' chunks filling the
/// threads around them, so that no thread idles while another still has a whole camera left. The
/// first exception stops the work and is thrown again as it was (std::bad_alloc included).
/// `progress(done_fraction)`, where given, is called from the calling thread after each piece of
/// its work: the share of the jobs and of the cameras' spans done (each job and camera counts
/// one).
void simulateEventCameras(std::size_t n,
                          const std::function<EventCameraSimulation(std::size_t)>& make,
                          const std::function<void(std::size_t, EventCameraRecording&&)>& finished,
                          int threads, const std::vector<std::function<void()>>& other_jobs = {},
                          TimeUs chunk_us = kCameraChunkUs,
                          const std::function<void(double)>& progress = {});

/// What an event camera sees of the ball at one time: exact truth for labels and evaluation.
struct BallView {
  TimeUs t_us = 0;
  bool in_front = false;  ///< in front of the camera
  bool in_image = false;  ///< centre projects inside the image
  Vec2 centre_px = Vec2::Zero();
  double radius_px = 0;
  Vec2 velocity_px_per_ms = Vec2::Zero();
  double occluded = 0;  ///< share of the ball's silhouette hidden (players, racket, net, table)
  [[nodiscard]] bool visible(double max_occluded = 0.8) const {
    return in_image && occluded <= max_occluded;
  }
};

/// The ball's projection and visibility in a camera at time t (occlusion from 17 rays: the centre
/// and 16 points on the silhouette's rim, against the static scene and the players).
BallView viewBall(const CameraRenderer& renderer, const DynamicScene& scene, double t_s);

}  // namespace rallies::sim
