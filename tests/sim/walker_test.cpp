// People walking in the background: their beat, pace, gait and placement in the lab.
#include <gtest/gtest.h>

#include "rallies/core/error.hpp"
#include "rallies/sim/event_camera_sim.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/render.hpp"
#include "rallies/sim/walker.hpp"

namespace rallies::sim {
namespace {

WalkerPath beat() {
  WalkerPath p;
  p.a_m = Vec3(-1.0, 3.0, 0.0);
  p.b_m = Vec3(2.0, 3.0, 0.0);
  p.speed_mps = 1.2;
  p.pause_s = 1.0;
  return p;
}

/// A pinhole event camera of w x h pixels, focal length f, centred principal point.
CameraModel eventCamera(int w, int h, double f, const Pose& pose) {
  CameraModel cam;
  cam.name = "test";
  cam.kind = CameraKind::Event;
  cam.width_px = w;
  cam.height_px = h;
  cam.fx_px = cam.fy_px = f;
  cam.cx_px = 0.5 * w;
  cam.cy_px = 0.5 * h;
  cam.world_from_camera = pose;
  return cam;
}

TEST(Walker, WalksItsBeatToAndFroAtItsPace) {
  const WalkerAnimator w(beat(), PlayerLook{});
  // One leg takes 15/8 L / v = 4.6875 s; then a 1 s pause at b, the way back, a pause at a.
  const double leg = 15.0 / 8.0 * 3.0 / 1.2;
  EXPECT_LT((w.positionAt(0.0) - Vec3(-1, 3, 0)).norm(), 1e-12);
  EXPECT_LT((w.positionAt(leg + 0.5) - Vec3(2, 3, 0)).norm(), 1e-12);
  EXPECT_LT((w.positionAt(2 * leg + 2.0 + 1e-9) - Vec3(-1, 3, 0)).norm(), 1e-6);
  EXPECT_NEAR(w.speedAt(0.5 * leg), 1.2, 1e-12);  // the peak, half-way
  EXPECT_EQ(w.speedAt(leg + 0.5), 0.0);           // pausing
  double top = 0;
  for (double t = 0; t < 30; t += 0.01) {
    const Vec3 p = w.positionAt(t);
    ASSERT_GE(p.x(), -1.0 - 1e-12);
    ASSERT_LE(p.x(), 2.0 + 1e-12);
    ASSERT_NEAR(p.y(), 3.0, 1e-12);
    // The position's rate of change is the reported speed.
    const double fd = (w.positionAt(t + 1e-5) - w.positionAt(t - 1e-5)).norm() / 2e-5;
    ASSERT_NEAR(fd, w.speedAt(t), 1e-3) << t;
    top = std::max(top, w.speedAt(t));
  }
  EXPECT_NEAR(top, 1.2, 1e-3);
  // Facing the way it walks, turned round after the pause.
  EXPECT_LT((w.headingAt(0.5 * leg) - Vec3::UnitX()).norm(), 1e-12);
  EXPECT_LT((w.headingAt(1.5 * leg + 1.0) + Vec3::UnitX()).norm(), 1e-9);
}

TEST(Walker, LegsSwingWhileWalkingAndStandStillWhilePausing) {
  const WalkerAnimator w(beat(), PlayerLook{});
  const double leg = 15.0 / 8.0 * 3.0 / 1.2;
  const auto feet = [&](double t) {
    std::vector<Primitive> prims;
    w.primitives(t, 3, prims);
    std::vector<Vec3> f;
    for (const auto& p : prims) {
      EXPECT_EQ(p.object, 3);
      if (p.kind == Primitive::Kind::Sphere && p.radius_m == 0.05) f.push_back(p.a);
    }
    return f;
  };
  // Walking: the feet are apart along the walk at some point of every stride, and on the floor.
  double apart = 0;
  for (double t = 0.4 * leg; t < 0.6 * leg; t += 0.02) {
    const auto f = feet(t);
    ASSERT_EQ(f.size(), 2u);
    apart = std::max(apart, std::abs(f[0].x() - f[1].x()));
    for (const auto& p : f) {
      EXPECT_GT(p.z(), -0.76);
      EXPECT_LT(p.z(), -0.76 + 0.25);
    }
  }
  EXPECT_GT(apart, 0.4);
  // Pausing (and turning round): side by side, whichever way it faces.
  for (const double t : {leg + 0.1, leg + 0.5, leg + 0.9}) {
    const auto f = feet(t);
    EXPECT_LT(std::abs((f[0] - f[1]).dot(w.headingAt(t))), 1e-9);
  }
  // Head at about the walker's height.
  std::vector<Primitive> prims;
  w.primitives(leg + 0.5, 1, prims);
  EXPECT_NEAR(prims.front().a.z() + 0.76 + 0.11, PlayerLook{}.height_m, 0.1);
}

TEST(Walker, BadPathsFailClearly) {
  WalkerPath p = beat();
  p.b_m = p.a_m + Vec3(0.2, 0, 0);
  EXPECT_THROW(WalkerAnimator(p, PlayerLook{}), Error);
  p = beat();
  p.speed_mps = 0;
  EXPECT_THROW(WalkerAnimator(p, PlayerLook{}), Error);
  p = beat();
  p.pause_s = -1;
  EXPECT_THROW(WalkerAnimator(p, PlayerLook{}), Error);
  EXPECT_THROW(makeWalkers(3, labLook('A'), 1), Error);
}

TEST(Walker, BackgroundPeopleKeepToTheSideWallsOfEachLab) {
  for (const char lab : {'A', 'B'}) {
    const LabLook look = labLook(lab);
    EXPECT_TRUE(makeWalkers(0, look, 5).empty());
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      const auto walkers = makeWalkers(2, look, seed);
      ASSERT_EQ(walkers.size(), 2u);
      EXPECT_LT(walkers[0].positionAt(0).y(), 0);  // one on each side
      EXPECT_GT(walkers[1].positionAt(0).y(), 0);
      for (const auto& w : walkers) {
        for (double t = 0; t < 20; t += 0.05) {
          std::vector<Primitive> prims;
          w.primitives(t, 1, prims);
          for (const auto& p : prims) {
            // Inside the cage, and well clear of the table (1.525 m wide) and the ball's flights.
            const bool capsule = p.kind == Primitive::Kind::Capsule;
            for (const Vec3& x : {p.a, capsule ? p.b : p.a}) {
              ASSERT_LT(std::abs(x.x()), look.cage_half_x_m - 0.2);
              ASSERT_LT(std::abs(x.y()), look.cage_half_y_m - 0.1);
              ASSERT_GT(std::abs(x.y()), 1.9);
            }
          }
        }
      }
      // Deterministic by seed.
      EXPECT_EQ(makeWalkers(2, look, seed)[1].positionAt(3.3), walkers[1].positionAt(3.3));
    }
  }
}

TEST(Walker, PresetsAskForThemAndScenesShowThem) {
  const RallyPreset p = parsePreset("name: x\nbackground_people: 2\n", "test.yaml");
  EXPECT_EQ(p.background_people, 2);
  EXPECT_EQ(parsePreset("name: x\n", "test.yaml").background_people, 0);
  EXPECT_THROW(parsePreset("name: x\nbackground_people: 3\n", "test.yaml"), Error);
  EXPECT_THROW(parsePreset("name: x\nbackground_people: one\n", "test.yaml"), Error);
  // In a scene they come after the players, with their own object numbers.
  const Rally empty;
  const LabLook look = labLook('A');
  const DynamicScene scene(empty, {}, look, {}, makeWalkers(2, look, 9));
  std::vector<Primitive> prims;
  scene.playerPrimitives(1.0, prims);
  ASSERT_FALSE(prims.empty());
  EXPECT_EQ(prims.front().object, 1);
  EXPECT_EQ(prims.back().object, 2);
}

TEST(Walker, AWalkerMakesEventsInAnEventCamera) {
  // A small camera 3 m from a walker's beat, no noise: events while someone walks by, none in the
  // empty scene.
  const CameraModel cam =
      eventCamera(160, 120, 150, lookAt(Vec3(0.5, 0.0, 0.5), Vec3(0.5, 3.0, 0.0), Vec3::UnitZ()));
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally empty;
  EventSensorConfig cfg;
  cfg.shot_noise_rate_hz = 0;
  cfg.leak_rate_hz = 0;
  cfg.hot_pixel_fraction = 0;
  const DynamicScene nobody(empty, {}, look);
  EXPECT_EQ(simulateEventCamera(r, nobody, cfg, 1, 0, 100000).events.size(), 0u);
  WalkerPath p = beat();
  p.phase_s = 1.0;  // mid-stride in front of the camera
  const DynamicScene walking(empty, {}, look, {}, {WalkerAnimator(p, PlayerLook{})});
  const auto rec = simulateEventCamera(r, walking, cfg, 1, 0, 100000);
  EXPECT_GT(rec.events.size(), 500u);
}

TEST(Walker, AWalkerBesideACameraCostsOnlyWhatItCovers) {
  // A corner camera at head height right beside the walker's beat, looking away from it: the
  // walker's limbs reach the camera's plane beside the lens, so they cannot be bounded by their
  // projection; they must not make the camera render its whole image every step.
  const CameraModel cam =
      eventCamera(640, 360, 420, lookAt(Vec3(0.5, 2.75, 1.5), Vec3(0.5, 0.0, 0.4), Vec3::UnitZ()));
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally empty;
  WalkerPath p = beat();
  p.phase_s = 1.0;
  const DynamicScene walking(empty, {}, look, {}, {WalkerAnimator(p, PlayerLook{})});
  std::vector<Primitive> prims;
  walking.primitives(0.05, prims);
  int near_plane = 0;
  for (const auto& q : prims) {
    const Vec3 xc = cam.world_from_camera.R.transpose() * (q.a - cam.world_from_camera.t);
    if (std::abs(xc.z()) < 0.4) ++near_plane;
  }
  ASSERT_GT(near_plane, 0);  // the case this test is about
  const auto rec = simulateEventCamera(r, walking, EventSensorConfig{}, 1, 0, 100000);
  ASSERT_GT(rec.sim.steps, 0u);
  const double per_step = double(rec.sim.rendered_pixels) / double(rec.sim.steps);
  EXPECT_LT(per_step, 0.25 * cam.width_px * cam.height_px);
}

}  // namespace
}  // namespace rallies::sim
