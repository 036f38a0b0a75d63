// Players are rendered at the slow period while they barely move: the events then are those of
// rendering every millisecond, within a few per cent per 50 ms, with nothing dropped late. Tiles
// that only slowly moving things touch are rendered at the slow period (or twice it) through the
// strokes: the events stay those of rendering every marked tile every step, pixel by pixel, while
// far fewer pixels are rendered.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <unordered_map>
#include <vector>

#include "rallies/core/rig.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/event_camera_sim.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::sim {
namespace {

/// Lab A's camera ev_a1 over an elite rally (generator seed 2, rally 0) with its players, and a
/// sensor without noise, so that event streams can be compared one to one.
struct EliteRally {
  EliteRally()
      : rig(loadRig(std::string(RALLIES_SOURCE_DIR) + "/configs/lab_a.yaml")),
        look(labLook('A')),
        renderer(rig.camera("ev_a1"), staticScene(look), look),
        rally(RallyGenerator(
                  loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/elite.yaml"),
                  physics::Environment{}, 2)
                  .generate(0)),
        scene(rally, makePlayers(rally, 2), look) {
    sensor.shot_noise_rate_hz = 0;
    sensor.leak_rate_hz = 0;
    sensor.hot_pixel_fraction = 0;
  }
  Rig rig;
  LabLook look;
  CameraRenderer renderer;
  Rally rally;
  DynamicScene scene;
  EventSensorConfig sensor;
};

/// An event stream's times per (pixel, polarity), to find an event's counterparts.
class PixelTimes {
 public:
  explicit PixelTimes(const std::vector<Event>& events) {
    for (const auto& e : events) times_[key(e)].push_back(e.t_us);  // time-ordered: events are
  }
  /// Share of `a`'s events with an event of the same pixel and polarity here within tol_us.
  [[nodiscard]] double matchedShare(const std::vector<Event>& a, TimeUs tol_us) const {
    std::size_t matched = 0;
    for (const auto& e : a) {
      const auto it = times_.find(key(e));
      if (it == times_.end()) continue;
      const auto lo = std::lower_bound(it->second.begin(), it->second.end(), e.t_us - tol_us);
      matched += lo != it->second.end() && *lo <= e.t_us + tol_us;
    }
    return a.empty() ? 1.0 : double(matched) / double(a.size());
  }

 private:
  static std::uint64_t key(const Event& e) {
    return (std::uint64_t(e.y) << 17 | std::uint64_t(e.x) << 1) | std::uint64_t(e.p != 0);
  }
  std::unordered_map<std::uint64_t, std::vector<TimeUs>> times_;
};

TEST(EventCameraSim, SlowStepsBetweenStrokesGiveTheSameEvents) {
  const EliteRally lab;
  const Rally& rally = lab.rally;
  // The first 0.4 s: players waiting, then the serve's toss and swing.
  const TimeUs t0 = TimeUs(std::llround(rally.trajectory.startTime() * 1e6)), t1 = t0 + 400000;
  EventCameraSimOptions every_ms;
  every_ms.player_slow_step_us = every_ms.player_step_us;
  const auto ref = simulateEventCamera(lab.renderer, lab.scene, lab.sensor, 4, t0, t1, every_ms);
  const auto got =
      simulateEventCamera(lab.renderer, lab.scene, lab.sensor, 4, t0, t1, EventCameraSimOptions{});
  EXPECT_EQ(ref.sim.slow_steps, 0u);
  EXPECT_GT(got.sim.slow_steps, got.sim.steps / 4);  // the waiting part runs at the slow period
  EXPECT_LT(got.sim.slow_steps, got.sim.steps);      // the swing does not
  EXPECT_LT(got.sim.rendered_pixels, ref.sim.rendered_pixels);
  EXPECT_EQ(got.sim.late_dropped, 0u);
  ASSERT_GT(ref.events.size(), 10000u);
  EXPECT_TRUE(std::is_sorted(got.events.begin(), got.events.end(),
                             [](const Event& a, const Event& b) { return a.t_us < b.t_us; }));
  // Events per 50 ms: the same within 5 % of the larger count (plus a small floor).
  std::vector<double> a(8, 0), b(8, 0);
  for (const auto& e : ref.events) a[std::size_t(std::min<TimeUs>(7, (e.t_us - t0) / 50000))]++;
  for (const auto& e : got.events) b[std::size_t(std::min<TimeUs>(7, (e.t_us - t0) / 50000))]++;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(b[k], a[k], 0.05 * std::max(a[k], b[k]) + 200) << "bin " << k;
  }
}

TEST(EventCameraSim, SlowTilesGiveTheEventsOfRenderingEveryTile) {
  const EliteRally lab;
  const Rally& rally = lab.rally;
  ASSERT_GE(rally.shots.size(), 2u);
  // 0.3 s around the second shot: the return stroke, the other player waiting.
  const TimeUs hit = TimeUs(std::llround(rally.shots[1].t_s * 1e6));
  const TimeUs t0 = hit - 200000, t1 = hit + 100000;
  EventCameraSimOptions every_tile;
  every_tile.slow_tiles = false;
  const auto ref = simulateEventCamera(lab.renderer, lab.scene, lab.sensor, 4, t0, t1, every_tile);
  const auto got =
      simulateEventCamera(lab.renderer, lab.scene, lab.sensor, 4, t0, t1, EventCameraSimOptions{});
  ASSERT_GT(ref.events.size(), 50000u);
  // The same steps; fewer pixels rendered.
  EXPECT_EQ(got.sim.steps, ref.sim.steps);
  EXPECT_EQ(got.sim.slow_steps, ref.sim.slow_steps);
  EXPECT_LT(double(got.sim.rendered_pixels), 0.75 * double(ref.sim.rendered_pixels));
  EXPECT_EQ(got.sim.late_dropped, 0u);
  EXPECT_TRUE(std::is_sorted(got.events.begin(), got.events.end(),
                             [](const Event& a, const Event& b) { return a.t_us < b.t_us; }));
  // The same number of events, per 20 ms, within 5 % (plus a small floor).
  std::vector<double> a(15, 0), b(15, 0);
  for (const auto& e : ref.events) a[std::size_t(std::min<TimeUs>(14, (e.t_us - t0) / 20000))]++;
  for (const auto& e : got.events) b[std::size_t(std::min<TimeUs>(14, (e.t_us - t0) / 20000))]++;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(b[k], a[k], 0.05 * std::max(a[k], b[k]) + 100) << "bin " << k;
  }
  // Pixel by pixel, each event has its counterpart (same pixel and polarity) within the slow
  // period (2 ms) both ways, nearly all within 1 ms, the ball's included.
  const PixelTimes in_ref(ref.events), in_got(got.events);
  const double got_2ms = in_ref.matchedShare(got.events, 2000);
  const double ref_2ms = in_got.matchedShare(ref.events, 2000);
  const double got_1ms = in_ref.matchedShare(got.events, 1000);
  const double ref_1ms = in_got.matchedShare(ref.events, 1000);
  std::printf(
      "events %zu / %zu, matched within 1 ms %.4f / %.4f, 2 ms %.4f / %.4f, rendered "
      "pixels %.3f\n",
      got.events.size(), ref.events.size(), got_1ms, ref_1ms, got_2ms, ref_2ms,
      double(got.sim.rendered_pixels) / double(ref.sim.rendered_pixels));
  EXPECT_GT(got_2ms, 0.99);
  EXPECT_GT(ref_2ms, 0.99);
  EXPECT_GT(got_1ms, 0.94);
  EXPECT_GT(ref_1ms, 0.94);
}

}  // namespace
}  // namespace rallies::sim
