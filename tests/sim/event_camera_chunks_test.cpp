// An event camera simulated in pieces (EventCameraSimulation), or several interleaved on fewer
// threads (simulateEventCameras), gives exactly the events of one uninterrupted simulation.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <new>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/event_camera_sim.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::sim {
namespace {

struct Lab {
  Rig rig = loadRig(std::string(RALLIES_SOURCE_DIR) + "/configs/lab_a.yaml");
  LabLook look = labLook('A');
  Rally rally =
      RallyGenerator(loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/elite.yaml"),
                     physics::Environment{}, 3)
          .generate(0);
  DynamicScene scene{rally, makePlayers(rally, 3), look};
  // 150 ms from the serve on: players, the ball and noise.
  TimeUs t0 = TimeUs(std::llround(rally.trajectory.startTime() * 1e6)) + 200000;
  TimeUs t1 = t0 + 150000;
};

TEST(EventCameraSimulation, PiecesGiveTheEventsOfOneRun) {
  const Lab lab;
  const CameraRenderer r(lab.rig.camera("ev_a1"), staticScene(lab.look), lab.look);
  const EventSensorConfig sensor;  // defaults: noise, leaks and hot pixels on
  const auto ref = simulateEventCamera(r, lab.scene, sensor, 5, lab.t0, lab.t1);
  ASSERT_GT(ref.events.size(), 1000u);

  EventCameraSimulation sim(r, lab.scene, sensor, 5, lab.t0, lab.t1);
  EXPECT_EQ(sim.time(), lab.t0);
  EXPECT_FALSE(sim.done());
  // Uneven pieces, some shorter than a step, one asked for in the past.
  TimeUs t = lab.t0;
  for (const TimeUs piece : {700, 3100, 1, 0, 25000, 13333}) {
    t += piece;
    sim.advanceTo(t);
    EXPECT_GE(sim.time(), std::min(t, lab.t1));
  }
  sim.advanceTo(lab.t0);  // already past: nothing happens
  EXPECT_FALSE(sim.done());
  const auto got = sim.finish();
  EXPECT_EQ(got.events, ref.events);
  EXPECT_EQ(got.triggers.size(), ref.triggers.size());
  EXPECT_EQ(got.sim.steps, ref.sim.steps);
  EXPECT_EQ(got.sim.late_dropped, 0u);
  EXPECT_THROW(sim.finish(), Error);
  EXPECT_THROW(sim.advanceTo(lab.t1), Error);
}

TEST(EventCameraSimulation, InterleavedCamerasGiveTheirOwnEvents) {
  const Lab lab;
  const std::vector<std::string> names{"ev_a1", "ev_a2", "ev_b1"};
  std::vector<std::vector<Event>> ref;
  for (std::size_t k = 0; k < names.size(); ++k) {
    const CameraRenderer r(lab.rig.camera(names[k]), staticScene(lab.look), lab.look);
    ref.push_back(
        simulateEventCamera(r, lab.scene, EventSensorConfig{}, 10 + k, lab.t0, lab.t1).events);
  }
  for (const int threads : {1, 2}) {
    std::vector<std::optional<CameraRenderer>> renderers(names.size());
    std::vector<std::vector<Event>> got(names.size());
    std::atomic<int> others{0};
    std::vector<std::function<void()>> jobs(3, [&] { ++others; });
    const std::thread::id caller = std::this_thread::get_id();
    std::vector<double> reported;
    simulateEventCameras(
        names.size(),
        [&](std::size_t k) {
          renderers[k].emplace(lab.rig.camera(names[k]), staticScene(lab.look), lab.look);
          return EventCameraSimulation(*renderers[k], lab.scene, EventSensorConfig{}, 10 + k,
                                       lab.t0, lab.t1);
        },
        [&](std::size_t k, EventCameraRecording&& rec) { got[k] = std::move(rec.events); }, threads,
        jobs, 7000,
        [&](double f) {
          EXPECT_EQ(std::this_thread::get_id(), caller);  // the calling thread only
          reported.push_back(f);
        });
    EXPECT_EQ(others.load(), 3) << threads << " threads";
    // The progress rises through the cameras' spans. How many pieces the calling thread does
    // beside a second thread depends on the scheduler (under load it can be only a few), so only
    // one thread's reports are counted: one per job and one per piece of each camera's span,
    // which takes several 7 ms pieces (a piece can end past its 7 ms, at the step it falls in).
    ASSERT_FALSE(reported.empty()) << threads << " threads";
    for (std::size_t i = 1; i < reported.size(); ++i)
      EXPECT_LE(reported[i - 1], reported[i] + 1e-12) << i;
    EXPECT_GT(reported.front(), 0.0);
    EXPECT_LE(reported.back(), 1.0 + 1e-12);
    if (threads == 1) {
      EXPECT_GT(reported.size(), jobs.size() + 10 * names.size());
      EXPECT_LT(reported[reported.size() / 2], 1.0);
      EXPECT_DOUBLE_EQ(reported.back(), 1.0);  // it did all the work
    }
    for (std::size_t k = 0; k < names.size(); ++k) {
      EXPECT_EQ(got[k], ref[k]) << names[k] << ", " << threads << " threads";
    }
  }
}

TEST(EventCameraSimulation, AFailureStopsTheWorkAndIsThrown) {
  const Lab lab;
  std::optional<CameraRenderer> r;
  int finished = 0;
  const auto make = [&](std::size_t k) -> EventCameraSimulation {
    if (k == 1) throw Error("camera 1 cannot be made");
    r.emplace(lab.rig.camera("ev_a1"), staticScene(lab.look), lab.look);
    return EventCameraSimulation(*r, lab.scene, EventSensorConfig{}, 1, lab.t0, lab.t1);
  };
  try {
    simulateEventCameras(
        2, make, [&](std::size_t, EventCameraRecording&&) { ++finished; }, 1);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera 1 cannot be made"), std::string::npos);
  }
  EXPECT_EQ(finished, 0);  // camera 0 was not run to its end after the failure
  EXPECT_THROW(simulateEventCameras(
                   1, make, [](std::size_t, EventCameraRecording&&) {}, 1, {}, 0),
               Error);  // chunk of no time
  // The first failure keeps its type: running out of memory stays std::bad_alloc, which
  // writeRecording turns into a message naming the largest camera.
  const auto no_memory = [&](std::size_t) -> EventCameraSimulation { throw std::bad_alloc(); };
  EXPECT_THROW(simulateEventCameras(
                   2, no_memory, [](std::size_t, EventCameraRecording&&) {}, 2),
               std::bad_alloc);
}

}  // namespace
}  // namespace rallies::sim
