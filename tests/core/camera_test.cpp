// Projection, distortion and apparent-radius checks against independent computations.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rallies/core/camera.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/core/table.hpp"

namespace rallies {
namespace {

/// An event camera with the distortion of lab A's first unit.
CameraModel labAEventCamera() {
  CameraModel c;
  c.name = "ev";
  c.kind = CameraKind::Event;
  c.width_px = 1280;
  c.height_px = 720;
  c.fx_px = 851.2;
  c.fy_px = 850.4;
  c.cx_px = 641.8;
  c.cy_px = 358.1;
  c.distortion = RadTan{-0.081, 0.052, 0.0004, -0.0003};
  c.world_from_camera = lookAt(Vec3(-2.0, -1.6, 1.9), Vec3(-0.5, -0.15, 0.4));
  return c;
}

CameraModel pinhole(double f, int w, int h) {
  CameraModel c;
  c.name = "pin";
  c.width_px = w;
  c.height_px = h;
  c.fx_px = c.fy_px = f;
  c.cx_px = 0.5 * w;
  c.cy_px = 0.5 * h;
  return c;
}

/// Largest entry of |a - b| relative to the largest entry of |b|.
template <typename A, typename B>
double relErr(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

void expectProjectionRoundTrip(const CameraModel& cam, double step_px) {
  double worst = 0;
  int n = 0;
  for (double v = 0; v <= cam.height_px + 1e-9; v += step_px) {
    for (double u = 0; u <= cam.width_px + 1e-9; u += step_px) {
      const Vec2 uv(u, v);
      const Ray ray = unproject(cam, uv);
      ASSERT_NEAR(ray.direction.norm(), 1.0, 1e-12);
      for (double depth : {0.3, 3.0, 25.0}) {
        const auto back = project(cam, ray.origin_m + depth * ray.direction);
        ASSERT_TRUE(back.has_value()) << u << "," << v;
        worst = std::max(worst, (*back - uv).norm());
        ++n;
      }
    }
  }
  EXPECT_LT(worst, 1e-6) << cam.name << " over " << n << " pixels";
}

TEST(Camera, ProjectUnprojectRoundTripCoversWholeImage) {
  expectProjectionRoundTrip(labAEventCamera(), 4.0);
}

TEST(Camera, ProjectUnprojectRoundTripForEveryShippedCamera) {
  for (const char* file : {"/configs/lab_a.yaml", "/configs/lab_b.yaml"}) {
    const Rig rig = loadRig(std::string(RALLIES_SOURCE_DIR) + file);
    for (const auto& cam : rig.cameras) expectProjectionRoundTrip(cam, 40.0);
  }
}

TEST(Camera, UnprojectedRayPointsIntoTheScene) {
  const CameraModel cam = labAEventCamera();
  const Ray ray = unproject(cam, Vec2(cam.cx_px, cam.cy_px));
  // The principal point looks along the optical axis.
  EXPECT_LT((ray.direction - cam.world_from_camera.R.col(2)).norm(), 1e-12);
  EXPECT_LT((ray.origin_m - cam.world_from_camera.t).norm(), 1e-15);
}

TEST(Distortion, DistortUndistortRoundTrip) {
  const RadTan d{-0.081, 0.052, 0.0004, -0.0003};
  double worst_a = 0;
  double worst_b = 0;
  for (double y = -0.5; y <= 0.5; y += 0.01) {
    for (double x = -0.85; x <= 0.85; x += 0.01) {
      const Vec2 xn(x, y);
      worst_a = std::max(worst_a, (undistort(d, distort(d, xn)) - xn).norm());
      worst_b = std::max(worst_b, (distort(d, undistort(d, xn)) - xn).norm());
    }
  }
  EXPECT_LT(worst_a, 1e-12);
  EXPECT_LT(worst_b, 1e-12);
}

TEST(Distortion, UndistortFromANeighbourGivesTheSamePoint) {
  // Started from the answer for a point a pixel away (f = 850 px), as a renderer's ray table does.
  const RadTan d{-0.081, 0.052, 0.0004, -0.0003};
  double worst = 0;
  for (double y = -0.45; y <= 0.45; y += 0.05) {
    Vec2 prev = undistort(d, Vec2(-0.8, y));
    for (double x = -0.8 + 1.0 / 850; x <= 0.8; x += 1.0 / 850) {
      const Vec2 xd(x, y);
      const Vec2 got = undistort(d, xd, prev);
      worst = std::max(worst, (got - undistort(d, xd)).norm());
      EXPECT_LT((distort(d, got) - xd).norm(), 1e-14);
      prev = got;
    }
  }
  EXPECT_LT(worst, 1e-14);
  // No distortion: the point itself, whatever the start.
  EXPECT_EQ(undistort(RadTan{}, Vec2(0.3, -0.2), Vec2(5, 5)), Vec2(0.3, -0.2));
}

TEST(Distortion, DistortMatchesFormula) {
  // One point by hand: x = 0.3, y = -0.2, r^2 = 0.13.
  const RadTan d{-0.1, 0.05, 0.001, -0.002};
  const double r2 = 0.13;
  const double radial = 1 - 0.1 * r2 + 0.05 * r2 * r2;
  const Vec2 expected(0.3 * radial + 2 * 0.001 * 0.3 * -0.2 - 0.002 * (r2 + 2 * 0.09),
                      -0.2 * radial + 0.001 * (r2 + 2 * 0.04) + 2 * -0.002 * 0.3 * -0.2);
  EXPECT_LT((distort(d, Vec2(0.3, -0.2)) - expected).norm(), 1e-15);
  EXPECT_EQ(distort(RadTan{}, Vec2(0.3, -0.2)), Vec2(0.3, -0.2));
}

TEST(Distortion, JacobianMatchesCentralDifferences) {
  const RadTan d{-0.081, 0.052, 0.0004, -0.0003};
  const double h = 1e-6;
  for (const Vec2& xn :
       {Vec2(0.0, 0.0), Vec2(0.3, -0.2), Vec2(-0.7, 0.4), Vec2(0.75, 0.42), Vec2(-0.1, -0.45)}) {
    Mat2 fd;
    for (int k = 0; k < 2; ++k) {
      Vec2 e = Vec2::Zero();
      e[k] = h;
      fd.col(k) = (distort(d, xn + e) - distort(d, xn - e)) / (2 * h);
    }
    EXPECT_LT(relErr(distortJacobian(d, xn), fd), 1e-6) << xn.transpose();
  }
}

TEST(Camera, ProjectWithJacobianMatchesCentralDifferences) {
  const CameraModel cam = labAEventCamera();
  const double h = 1e-5;
  int tested = 0;
  for (double v : {20.0, 200.0, 360.0, 700.0}) {
    for (double u : {20.0, 400.0, 640.0, 1260.0}) {
      const Ray ray = unproject(cam, Vec2(u, v));
      for (double depth : {0.5, 3.0}) {
        const Vec3 x = ray.origin_m + depth * ray.direction;
        const auto p = projectWithJacobian(cam, x);
        ASSERT_TRUE(p.has_value());
        EXPECT_LT((p->uv_px - *project(cam, x)).norm(), 1e-12);
        const Vec3 xc = cam.world_from_camera.inverse().apply(x);
        EXPECT_NEAR(p->depth_m, xc.z(), 1e-12);
        Mat23 fd;
        for (int k = 0; k < 3; ++k) {
          Vec3 e = Vec3::Zero();
          e[k] = h;
          fd.col(k) = (*project(cam, x + e) - *project(cam, x - e)) / (2 * h);
        }
        EXPECT_LT(relErr(p->J_px_per_m, fd), 1e-6) << u << "," << v << " at " << depth;
        ++tested;
      }
    }
  }
  EXPECT_EQ(tested, 32);
}

TEST(Camera, ProjectRejectsPointsBehind) {
  const CameraModel cam = labAEventCamera();
  const Vec3 behind = cam.world_from_camera.apply(Vec3(0.1, 0.0, -1.0));
  EXPECT_FALSE(project(cam, behind).has_value());
  EXPECT_FALSE(projectWithJacobian(cam, behind).has_value());
  EXPECT_FALSE(sees(cam, behind));
}

TEST(Camera, InImageHonoursMargin) {
  const CameraModel cam = pinhole(800, 1000, 600);
  EXPECT_TRUE(inImage(cam, Vec2(5, 5)));
  EXPECT_FALSE(inImage(cam, Vec2(5, 5), 10));
  EXPECT_TRUE(inImage(cam, Vec2(990, 590), 10));
  EXPECT_FALSE(inImage(cam, Vec2(990.5, 300), 10));
  EXPECT_FALSE(inImage(cam, Vec2(-0.1, 300)));
}

// ---- apparent radius ----------------------------------------------------------------------

TEST(ApparentRadius, OnAxisMatchesAnalytic) {
  for (const RadTan& d : {RadTan{}, RadTan{-0.081, 0.052, 0.0004, -0.0003}}) {
    CameraModel cam = pinhole(850, 1280, 720);
    cam.distortion = d;
    for (double dist : {0.05, 0.5, 3.0, 12.0}) {
      for (double r : {0.02, 0.04}) {
        if (dist <= r) continue;
        const double expected = 850 * r / std::sqrt(dist * dist - r * r);
        EXPECT_NEAR(apparentRadius(cam, Vec3(0, 0, dist), r), expected, 1e-9 * expected)
            << dist << " " << r;
      }
    }
  }
}

/// Radius of the circle with the area of the projected silhouette, from `n` rim rays of the cone
/// of tangents from the camera centre to the sphere.
double bruteForceRadius(const CameraModel& cam, const Vec3& centre, double radius, int n) {
  const Vec3 o = cam.world_from_camera.t;
  const Vec3 c = centre - o;
  const double d = c.norm();
  const Vec3 w = c / d;
  const Vec3 e1 = w.unitOrthogonal();
  const Vec3 e2 = w.cross(e1);
  const double sin_a = radius / d;
  const double cos_a = std::sqrt(1 - sin_a * sin_a);
  std::vector<Vec2> poly;
  for (int i = 0; i < n; ++i) {
    const double phi = 2 * kPi * i / n;
    const Vec3 dir = cos_a * w + sin_a * (std::cos(phi) * e1 + std::sin(phi) * e2);
    const auto uv = project(cam, o + d * cos_a * dir);  // the tangent point itself
    if (!uv) return -1;
    poly.push_back(*uv);
  }
  double area2 = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % n];
    area2 += a.x() * b.y() - a.y() * b.x();
  }
  return std::sqrt(std::abs(area2) / 2 / kPi);
}

TEST(ApparentRadius, OffAxisMatchesBruteForceSilhouette) {
  const CameraModel cam = labAEventCamera();
  int tested = 0;
  for (double v : {15.0, 180.0, 358.0, 540.0, 705.0}) {
    for (double u : {15.0, 320.0, 642.0, 960.0, 1265.0}) {
      const Ray ray = unproject(cam, Vec2(u, v));
      for (double dist : {0.8, 3.0, 6.0}) {
        const Vec3 centre = ray.origin_m + dist * ray.direction;
        const double brute = bruteForceRadius(cam, centre, kBallRadiusM, 720);
        const double r = apparentRadius(cam, centre, kBallRadiusM);
        EXPECT_NEAR(r, brute, 0.01 * brute) << u << "," << v << " at " << dist;
        ++tested;
      }
    }
  }
  EXPECT_EQ(tested, 75);
}

TEST(ApparentRadius, ExactEllipseAreaWithoutDistortion) {
  // A large sphere far off the axis: the silhouette is a strongly elongated ellipse.
  const CameraModel cam = pinhole(600, 1600, 1200);
  for (const Vec3& centre : {Vec3(1.2, 0.0, 2.0), Vec3(-0.9, 1.1, 2.0), Vec3(0.3, -0.2, 1.0)}) {
    const double brute = bruteForceRadius(cam, centre, 0.3, 4000);
    EXPECT_NEAR(apparentRadius(cam, centre, 0.3), brute, 1e-4 * brute) << centre.transpose();
  }
}

TEST(ApparentRadius, ZeroBehindOrAroundTheCamera) {
  const CameraModel cam = labAEventCamera();
  const Pose& pose = cam.world_from_camera;
  EXPECT_EQ(apparentRadius(cam, pose.apply(Vec3(0, 0, -3)), kBallRadiusM), 0.0);
  EXPECT_EQ(apparentRadius(cam, pose.apply(Vec3(0.5, 0.2, -0.01)), kBallRadiusM), 0.0);
  EXPECT_EQ(apparentRadius(cam, pose.apply(Vec3(0.005, 0, 0.01)), kBallRadiusM), 0.0);
  EXPECT_GT(apparentRadius(cam, pose.apply(Vec3(0, 0, 3)), kBallRadiusM), 0.0);
}

// ---- lookAt ---------------------------------------------------------------------------------

TEST(LookAt, TargetProjectsToPrincipalPointAndUpIsUp) {
  for (const RadTan& d : {RadTan{}, RadTan{-0.081, 0.052, 0.0004, -0.0003}}) {
    CameraModel cam = pinhole(850, 1280, 720);
    cam.cx_px = 641.8;
    cam.cy_px = 358.1;
    cam.distortion = d;
    for (const Vec3& pos : {Vec3(3.0, -2.0, 2.5), Vec3(-2.0, 1.6, 1.9), Vec3(0.0, 2.1, 0.2)}) {
      const Vec3 target(0.2, 0.1, 0.3);
      cam.world_from_camera = lookAt(pos, target);
      const Mat3& R = cam.world_from_camera.R;
      EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-12);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
      EXPECT_NEAR(R.col(0).z(), 0.0, 1e-12) << "image rows stay level";
      const auto uv = project(cam, target);
      ASSERT_TRUE(uv.has_value());
      EXPECT_LT((*uv - Vec2(cam.cx_px, cam.cy_px)).norm(), 1e-9);
      const auto above = project(cam, target + Vec3(0, 0, 0.1));
      ASSERT_TRUE(above.has_value());
      EXPECT_LT(above->y(), cam.cy_px - 1.0);
      if (d.isZero()) {
        EXPECT_NEAR(above->x(), cam.cx_px, 1e-9);
      }
    }
  }
}

TEST(LookAt, CustomUpRollsTheImage) {
  CameraModel cam = pinhole(850, 1280, 720);
  const Vec3 pos(0, 0, 3);
  const Vec3 target(0, 0, 0);
  // Looking straight down with world +x as "up": +x appears at the top of the image.
  cam.world_from_camera = lookAt(pos, target, Vec3::UnitX());
  const auto uv = project(cam, Vec3(0.5, 0, 0));
  ASSERT_TRUE(uv.has_value());
  EXPECT_LT(uv->y(), cam.cy_px - 10);
  EXPECT_NEAR(uv->x(), cam.cx_px, 1e-9);
}

TEST(LookAt, RejectsDegenerateDirections) {
  EXPECT_THROW(lookAt(Vec3(0, 0, 3), Vec3(0, 0, 0)), Error);  // up parallel to the view
  EXPECT_THROW(lookAt(Vec3(1, 1, 1), Vec3(1, 1, 1)), Error);  // no direction
}

// ---- validate --------------------------------------------------------------------------------

TEST(CameraValidate, AcceptsAGoodCamera) {
  EXPECT_NO_THROW(validate(labAEventCamera()));
}

TEST(CameraValidate, RejectsBadFields) {
  const auto expectError = [](CameraModel c, const std::string& needle) {
    try {
      validate(c);
      ADD_FAILURE() << "no error, expected: " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  CameraModel c = labAEventCamera();
  c.fx_px = 0;
  expectError(c, "focal lengths must be positive");
  c = labAEventCamera();
  c.cy_px = 800;
  expectError(c, "principal point");
  c = labAEventCamera();
  c.width_px = 0;
  expectError(c, "resolution must be positive");
  c = labAEventCamera();
  c.world_from_camera.R(0, 0) += 0.01;
  expectError(c, "not orthonormal");
  c = labAEventCamera();
  c.world_from_camera.R.col(0) *= -1;
  expectError(c, "reflection");
  c = labAEventCamera();
  c.kind = CameraKind::Frame;
  expectError(c, "frame_rate_hz");
  c.frame_rate_hz = 200;
  c.exposure_us = 6000;
  expectError(c, "exposure_us");
  c = labAEventCamera();
  c.distortion.k1 = -2.0;  // folds the image over itself before the corners
  expectError(c, "not invertible");
}

}  // namespace
}  // namespace rallies
