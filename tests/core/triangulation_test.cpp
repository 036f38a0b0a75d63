// Triangulation of exact and noisy projections, with outliers and several candidates per camera.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "rallies/core/triangulation.hpp"

namespace rallies {
namespace {

std::vector<CameraModel> ring(int n) {
  std::vector<CameraModel> cams;
  for (int i = 0; i < n; ++i) {
    CameraModel c;
    c.name = "cam";
    c.name += std::to_string(i);
    c.kind = CameraKind::Frame;
    c.width_px = 1440;
    c.height_px = 1080;
    c.fx_px = c.fy_px = 1000;
    c.cx_px = 720;
    c.cy_px = 540;
    c.distortion = RadTan{-0.1, 0.06, 0.0003, -0.0002};
    const double a = 2 * kPi * i / n;
    c.world_from_camera =
        lookAt(Vec3(4 * std::cos(a), 3 * std::sin(a), 2.0 + 0.2 * i), Vec3(0, 0, 0.2));
    cams.push_back(c);
  }
  return cams;
}

std::vector<Observation> exact(const std::vector<CameraModel>& cams, const Vec3& p) {
  std::vector<Observation> obs;
  for (std::size_t i = 0; i < cams.size(); ++i) obs.push_back({i, *project(cams[i], p), 1.0});
  return obs;
}

TEST(Triangulation, RecoversThePointFromExactProjections) {
  const auto cams = ring(5);
  for (const Vec3& p : {Vec3(0.3, -0.2, 0.4), Vec3(-1.2, 0.5, 0.05), Vec3(1.5, 0.7, 1.1)}) {
    const auto obs = exact(cams, p);
    EXPECT_LT((triangulateDlt(cams, obs) - p).norm(), 1e-6);
    const auto t = triangulate(cams, obs);
    ASSERT_TRUE(t.ok());
    EXPECT_LT((t.p_m - p).norm(), 1e-9);
    EXPECT_EQ(t.views, 5);
    EXPECT_LT(t.rms_px, 1e-6);
  }
}

TEST(Triangulation, CovarianceMatchesTheScatterUnderPixelNoise) {
  const auto cams = ring(4);
  const Vec3 p(0.4, 0.1, 0.3);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 0.5);
  double nees = 0;
  const int trials = 400;
  for (int k = 0; k < trials; ++k) {
    auto obs = exact(cams, p);
    for (auto& o : obs) {
      o.uv_px += Vec2(n(rng), n(rng));
      o.sigma_px = 0.5;
    }
    const auto t = triangulate(cams, obs);
    ASSERT_TRUE(t.ok());
    const Vec3 e = t.p_m - p;
    nees += e.dot(t.cov_m2.inverse() * e);
  }
  // The normalised estimation error squared averages the state dimension (3) when the covariance
  // is consistent.
  EXPECT_NEAR(nees / trials, 3.0, 0.45);
}

TEST(Triangulation, RejectsAFalseDetectionInOneCamera) {
  const auto cams = ring(5);
  const Vec3 p(0.2, 0.3, 0.5);
  auto obs = exact(cams, p);
  obs[2].uv_px += Vec2(80, -40);  // a shirt, say
  const auto robust = triangulate(cams, obs);
  ASSERT_TRUE(robust.ok());
  EXPECT_LT((robust.p_m - p).norm(), 1e-6);
  EXPECT_FALSE(robust.inlier[2]);
  EXPECT_EQ(robust.views, 4);
  EXPECT_GT(robust.residual_px[2], 50);
  TriangulationOptions plain;
  plain.robust = false;
  const auto naive = triangulate(cams, obs, plain);
  EXPECT_GT((naive.p_m - p).norm(), 0.01) << "the outlier must pull the plain estimate";
}

TEST(Triangulation, PicksTheConsistentCandidateAmongSeveralPerCamera) {
  const auto cams = ring(4);
  const Vec3 ball(0.1, -0.4, 0.6);
  const Vec3 floor_ball(1.0, 1.2, -0.74);
  auto obs = exact(cams, ball);
  // A second ball, visible to two cameras, listed first.
  std::vector<Observation> all;
  all.push_back({0, *project(cams[0], floor_ball), 1.0});
  all.push_back({1, *project(cams[1], floor_ball), 1.0});
  all.insert(all.end(), obs.begin(), obs.end());
  const auto t = triangulate(cams, all);
  ASSERT_TRUE(t.ok());
  EXPECT_LT((t.p_m - ball).norm(), 1e-6);
  EXPECT_EQ(t.views, 4);
  EXPECT_FALSE(t.inlier[0]);
  EXPECT_FALSE(t.inlier[1]);
}

// Whatever the robust selection went through, the observations marked inliers are those the
// returned point was refined from: refining from them alone gives the same point.
TEST(Triangulation, TheInliersAreWhatThePointWasRefinedFrom) {
  const auto cams = ring(5);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  int checked = 0;
  for (int k = 0; k < 3000; ++k) {
    const Vec3 p(u(rng), 0.6 * u(rng), 0.3 + 0.3 * u(rng));
    std::vector<Observation> obs;
    for (std::size_t c = 0; c < cams.size(); ++c) {
      Observation o{c, *project(cams[c], p) + Vec2(n(rng), n(rng)), 1.0};
      obs.push_back(o);
      // Near misses: a second candidate a few pixels off, in some cameras, around the gate.
      if (u(rng) > 0.0) {
        const double a = kPi * u(rng), d = 2.5 + 1.5 * u(rng);
        obs.push_back({c, o.uv_px + d * Vec2(std::cos(a), std::sin(a)), 1.0});
      }
    }
    TriangulationOptions opt;
    opt.inlier_px = 3.0;
    const auto t = triangulate(cams, obs, opt);
    if (!t.ok()) continue;
    std::vector<Observation> sel;
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (t.inlier[i]) sel.push_back(obs[i]);
    ASSERT_EQ(int(sel.size()), t.views);
    const auto r = refineTriangulation(cams, sel, triangulateDlt(cams, sel), opt.max_iterations);
    ASSERT_TRUE(r.ok());
    EXPECT_LT((r.p_m - t.p_m).norm(), 1e-9) << k;
    ++checked;
  }
  EXPECT_GT(checked, 2500);
}

TEST(Triangulation, VelocityFromImageVelocities) {
  const auto cams = ring(3);
  const Vec3 p(0.2, -0.1, 0.4);
  const Vec3 v(6.0, -1.0, 2.5);
  std::vector<ImageVelocity> vel;
  const double h = 1e-6;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const Vec2 u = (*project(cams[i], p + h * v) - *project(cams[i], p - h * v)) / (2 * h);
    vel.push_back({i, u, 50.0});
  }
  Mat3 cov;
  const auto est = triangulateVelocity(cams, p, vel, &cov);
  ASSERT_TRUE(est.has_value());
  EXPECT_LT((*est - v).norm(), 1e-4);
  EXPECT_GT(cov.trace(), 0.0);
  EXPECT_FALSE(triangulateVelocity(cams, p, std::span(vel).first(1)).has_value());
}

TEST(Triangulation, NeedsTwoCameras) {
  const auto cams = ring(3);
  const Vec3 p(0, 0, 0.3);
  std::vector<Observation> one{{0, *project(cams[0], p), 1.0}, {0, *project(cams[0], p), 1.0}};
  EXPECT_EQ(triangulate(cams, one).status, TriangulationStatus::TooFewViews);
  TriangulationOptions three;
  three.min_views = 3;
  auto obs = exact(cams, p);
  obs.pop_back();
  EXPECT_EQ(triangulate(cams, obs, three).status, TriangulationStatus::TooFewViews);
}

}  // namespace
}  // namespace rallies
