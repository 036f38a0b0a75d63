// Players are rendered at the slow period while they barely move: the events then are those of
// rendering every millisecond, within a few per cent per 50 ms, with nothing dropped late.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "rallies/core/rig.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/event_camera_sim.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::sim {
namespace {

TEST(EventCameraSim, SlowStepsBetweenStrokesGiveTheSameEvents) {
  const Rig rig = loadRig(std::string(RALLIES_SOURCE_DIR) + "/configs/lab_a.yaml");
  const CameraModel& cam = rig.camera("ev_a1");
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const RallyGenerator gen(
      loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/elite.yaml"),
      physics::Environment{}, 2);
  const Rally rally = gen.generate(0);
  const DynamicScene scene(rally, makePlayers(rally, 2), look);
  EventSensorConfig sensor;
  sensor.shot_noise_rate_hz = 0;
  sensor.leak_rate_hz = 0;
  sensor.hot_pixel_fraction = 0;
  // The first 0.4 s: players waiting, then the serve's toss and swing.
  const TimeUs t0 = TimeUs(std::llround(rally.trajectory.startTime() * 1e6)), t1 = t0 + 400000;
  EventCameraSimOptions every_ms;
  every_ms.player_slow_step_us = every_ms.player_step_us;
  const auto ref = simulateEventCamera(r, scene, sensor, 4, t0, t1, every_ms);
  const auto got = simulateEventCamera(r, scene, sensor, 4, t0, t1, EventCameraSimOptions{});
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

}  // namespace
}  // namespace rallies::sim
