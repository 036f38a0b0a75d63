// Association of multi-camera detections: gating, false detections, missing cameras, velocity.
#include <gtest/gtest.h>

#include <filesystem>

#include "rallies/core/rig.hpp"
#include "rallies/track/association.hpp"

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

}  // namespace
}  // namespace rallies::track
