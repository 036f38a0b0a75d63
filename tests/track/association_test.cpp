// Association of multi-camera detections: gating, false detections, missing cameras, velocity.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/track/association.hpp"
#include "rallies/track/offline.hpp"

namespace rallies::track {
namespace {

std::vector<CameraModel> eventCameras() {
  const Rig rig = loadRig(std::filesystem::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml");
  std::vector<CameraModel> out;
  for (std::size_t i : rig.indicesOf(CameraKind::Event)) out.push_back(rig.cameras[i]);
  return out;
}

CameraDetection exact(const std::vector<CameraModel>& cams, std::size_t k, const Vec3& p,
                      const Vec3& v) {
  const auto pr = projectWithJacobian(cams[k], p);
  return {k, pr->uv_px, Vec2(pr->J_px_per_m * v * 1e-3), 0.9};
}

TEST(Association, TriangulatesPositionAndVelocityFromEveryCamera) {
  const auto cams = eventCameras();
  const Vec3 p(0.4, -0.2, 0.3), v(-7.0, 1.0, 2.0);
  std::vector<CameraDetection> d;
  for (std::size_t k = 0; k < cams.size(); ++k) d.push_back(exact(cams, k, p, v));
  const auto a = associate(cams, d, 0.5, std::nullopt);
  ASSERT_TRUE(a.measurement.has_value());
  EXPECT_LT((a.measurement->p_m - p).norm(), 1e-6);
  ASSERT_TRUE(a.measurement->v_mps.has_value());
  EXPECT_LT((*a.measurement->v_mps - v).norm(), 1e-6);
  EXPECT_EQ(a.used.size(), cams.size());
  EXPECT_DOUBLE_EQ(a.measurement->t_s, 0.5);
}

TEST(Association, GatesAFalseDetectionAndSurvivesMissingCameras) {
  const auto cams = eventCameras();
  const Vec3 p(-0.6, 0.1, 0.25), v(5.0, 0.0, -1.0);
  std::vector<CameraDetection> d{exact(cams, 0, p, v), exact(cams, 2, p, v)};
  // A confident false detection (a player's hand) in camera 1, far from the predicted ball.
  CameraDetection hand = exact(cams, 1, p + Vec3(0.0, 0.6, 0.4), v);
  d.push_back(hand);
  GatePrediction pred{p + Vec3(0.005, -0.003, 0.002), Mat3::Identity() * 1e-4};
  const auto a = associate(cams, d, 0.0, pred);
  ASSERT_TRUE(a.measurement.has_value());
  EXPECT_EQ(a.gated_out, 1);
  EXPECT_EQ(a.used.size(), 2u);
  EXPECT_LT((a.measurement->p_m - p).norm(), 1e-6);
  // One camera left: no measurement.
  const std::vector<CameraDetection> one{exact(cams, 3, p, v)};
  EXPECT_FALSE(associate(cams, one, 0.0, pred).measurement.has_value());
  // Low confidence is ignored.
  std::vector<CameraDetection> weak{exact(cams, 0, p, v), exact(cams, 1, p, v)};
  weak[1].confidence = 0.05;
  EXPECT_FALSE(associate(cams, weak, 0.0, std::nullopt).measurement.has_value());
}

// Image velocities that give a speed no ball has (px/s read as px/ms) are left out; the
// position stays.
TEST(Association, LeavesOutAnImpossibleVelocity) {
  const auto cams = eventCameras();
  const Vec3 p(0.4, -0.2, 0.3);
  for (const double speed : {55.0, 65.0, 7000.0}) {
    const Vec3 v = speed * Vec3(-1, 0.1, 0.1).normalized();
    std::vector<CameraDetection> d;
    for (std::size_t k = 0; k < cams.size(); ++k) d.push_back(exact(cams, k, p, v));
    const auto a = associate(cams, d, 0.5, std::nullopt);
    ASSERT_TRUE(a.measurement.has_value()) << speed;
    EXPECT_LT((a.measurement->p_m - p).norm(), 1e-6) << speed;
    const bool kept = speed <= AssociationConfig{}.max_speed_mps;
    EXPECT_EQ(a.measurement->v_mps.has_value(), kept) << speed;
    EXPECT_EQ(a.velocity_dropped, !kept) << speed;
  }
}

}  // namespace
}  // namespace rallies::track

namespace rallies::track {
namespace {

// A flight towards the table, seen by every event camera with small pixel noise and a false
// detection now and then: the offline tracker follows it and predicts its bounce.
TEST(OfflineTracking, FollowsAFlightAndPredictsItsBounce) {
  const auto cams = eventCameras();
  const physics::Environment env;
  const physics::Propagator prop(env);
  const physics::BallState s0{Vec3(-1.2, 0.1, 0.35), Vec3(6.0, -0.3, 0.5), Vec3(0, 60, 0)};
  std::vector<physics::ContactEvent> events;
  (void)prop.propagate(s0, 0.0, 0.6, &events);
  ASSERT_FALSE(events.empty());
  ASSERT_EQ(events.front().type, physics::ContactType::Table);
  const double t_bounce = events.front().t_s;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 0.3);
  std::vector<TimedDetections> steps;
  for (int i = 0; i * 0.0025 < t_bounce - 0.05; ++i) {
    const double t = i * 0.0025;
    const auto s = prop.propagate(s0, 0.0, t).state;
    TimedDetections step{t, {}};
    for (std::size_t k = 0; k < cams.size(); ++k) {
      CameraDetection d = exact(cams, k, s.p_m, s.v_mps);
      d.uv_px += Vec2(g(rng), g(rng));
      step.detections.push_back(d);
    }
    if (i % 10 == 5) step.detections.push_back({1, Vec2(100, 100), Vec2(0, 0), 0.95});
    if (i % 7 == 3) step.detections.clear();  // a missing step
    steps.push_back(step);
  }
  const auto pts = trackDetections(cams, steps, env);
  ASSERT_EQ(pts.size(), steps.size());
  std::size_t measured = 0;
  for (const auto& p : pts) measured += p.measurement.has_value();
  EXPECT_GT(measured, steps.size() * 8 / 10);
  EXPECT_EQ(pts.back().segment, 1);  // one flight, one segment: the false detections are ignored
  ASSERT_TRUE(pts.back().estimate.has_value());
  const auto truth = prop.propagate(s0, 0.0, pts.back().t_s).state;
  EXPECT_LT((pts.back().estimate->state.p_m - truth.p_m).norm(), 0.005);
  ASSERT_TRUE(pts.back().bounce.has_value());
  EXPECT_LT((pts.back().bounce->p_m - events.front().before.p_m).norm(), 0.02);
  EXPECT_NEAR(pts.back().bounce->t_s, t_bounce, 0.003);
  // Every estimate is of its step's time, the missing steps' too (moved on from the last update,
  // not left where it was: at 6 m/s a step is 15 mm).
  std::size_t missing_with_estimate = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!pts[i].estimate || pts[i].t_s < 0.05) continue;
    EXPECT_DOUBLE_EQ(pts[i].estimate->t_s, pts[i].t_s) << i;
    const auto s = prop.propagate(s0, 0.0, pts[i].t_s).state;
    EXPECT_LT((pts[i].estimate->state.p_m - s.p_m).norm(), 0.006) << i;
    missing_with_estimate += steps[i].detections.empty();
  }
  EXPECT_GT(missing_with_estimate, 5u);
  // A hit: the ball comes back along a new flight from where it was. The gate keeps the new
  // flight's detections out at first; after a while they are taken without it and the tracker
  // starts a second segment on them.
  const double t_hit = steps.back().t_s + 0.0025;
  const auto at_hit = prop.propagate(s0, 0.0, t_hit).state;
  const physics::BallState back{at_hit.p_m, Vec3(-5.0, 0.4, 1.5), Vec3(0, -40, 0)};
  std::vector<TimedDetections> hit = steps;
  for (int i = 0; i < 40; ++i) {
    const double t = t_hit + i * 0.0025;
    const auto s = prop.propagate(back, t_hit, t).state;
    TimedDetections step{t, {}};
    for (std::size_t k = 0; k < cams.size(); ++k)
      step.detections.push_back(exact(cams, k, s.p_m, s.v_mps));
    hit.push_back(step);
  }
  const auto after = trackDetections(cams, hit, env);
  EXPECT_EQ(after.back().segment, 2);
  // How soon: 10 ms without a kept measurement, then every step's detections ungated until the
  // tracker's run of three rejections starts the segment (15 ms after the hit), and its 10 ms
  // of initialisation from the first of them (20 ms).
  double t_segment = 1e9, t_estimate = 1e9;
  for (const auto& p : after) {
    if (p.segment == 2) t_segment = std::min(t_segment, p.t_s);
    if (p.segment == 2 && p.estimate) t_estimate = std::min(t_estimate, p.t_s);
  }
  EXPECT_LE(t_segment - t_hit, 0.0151);
  EXPECT_LE(t_estimate - t_hit, 0.0201);
  ASSERT_TRUE(after.back().estimate.has_value());
  const auto truth_back = prop.propagate(back, t_hit, after.back().t_s).state;
  EXPECT_LT((after.back().estimate->state.p_m - truth_back.p_m).norm(), 0.01);
  EXPECT_LT((after.back().estimate->state.v_mps - truth_back.v_mps).norm(), 0.5);
  // Out of order, and a camera that is not there.
  std::vector<TimedDetections> bad{steps[3], steps[1]};
  EXPECT_THROW(trackDetections(cams, bad, env), Error);
  bad = {TimedDetections{0.0, {CameraDetection{9, Vec2(1, 1), std::nullopt, 1.0}}}};
  EXPECT_THROW(trackDetections(cams, bad, env), Error);
  EXPECT_THROW(trackDetections(std::span(cams.data(), 1), steps, env), Error);
}

}  // namespace
}  // namespace rallies::track
