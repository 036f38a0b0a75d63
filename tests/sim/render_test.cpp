// Scene primitives, the renderer, ball truth and the event-camera driver.
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "rallies/sim/event_camera_sim.hpp"

namespace rallies::sim {
namespace {

TEST(Primitives, RayIntersections) {
  Hit h;
  const Vec3 o = Vec3::Zero(), d = Vec3::UnitX();
  ASSERT_TRUE(intersect(sphere(Vec3(5, 0, 0), 1.0, Vec3::Ones()), o, d, 100, h));
  EXPECT_NEAR(h.t, 4.0, 1e-12);
  EXPECT_LT((h.n - Vec3(-1, 0, 0)).norm(), 1e-12);
  EXPECT_FALSE(intersect(sphere(Vec3(5, 0, 0), 1.0, Vec3::Ones()), o, d, 3.9, h));
  // Capsule along y through x = 3: the cylinder part, then an end cap.
  ASSERT_TRUE(intersect(capsule(Vec3(3, -1, 0), Vec3(3, 1, 0), 0.5, Vec3::Ones()), o, d, 100, h));
  EXPECT_NEAR(h.t, 2.5, 1e-12);
  const Vec3 d2 = Vec3(3, 1.4, 0).normalized();  // towards the cap at y = 1
  ASSERT_TRUE(intersect(capsule(Vec3(3, -1, 0), Vec3(3, 1, 0), 0.5, Vec3::Ones()), o, d2, 100, h));
  EXPECT_NEAR((o + h.t * d2 - Vec3(3, 1, 0)).norm(), 0.5, 1e-9);
  // Box face and its normal.
  ASSERT_TRUE(intersect(box(Vec3(4, 0, 0), Vec3(1, 1, 1), Vec3::Ones()), o, d, 100, h));
  EXPECT_NEAR(h.t, 3.0, 1e-12);
  EXPECT_LT((h.n - Vec3(-1, 0, 0)).norm(), 1e-12);
  // Disc: inside and outside its radius.
  EXPECT_TRUE(intersect(disc(Vec3(2, 0.05, 0), Vec3(-1, 0, 0), 0.1, Vec3::Ones()), o, d, 100, h));
  EXPECT_FALSE(intersect(disc(Vec3(2, 0.2, 0), Vec3(-1, 0, 0), 0.1, Vec3::Ones()), o, d, 100, h));
}

TEST(Primitives, PreparedRaysFindWhatIntersectFinds) {
  // Random primitives of every kind and random rays from one origin: hitDistance gives
  // intersect()'s distance (or none) and hitAt its normal, colour and object.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 o(0.3, -0.2, 2.5);
  Primitive ball = sphere(Vec3(0.1, 0.0, 0.2), 0.3, Vec3(1, 0.45, 0.05), 0);
  ball.texture = Texture::BallDots;
  std::vector<Primitive> prims{
      ball, capsule(Vec3(-0.5, 0.2, 0.0), Vec3(0.4, -0.3, 0.5), 0.15, Vec3(0.2, 0.3, 0.4), 1),
      capsule(Vec3(0.2, 0.2, 0.1), Vec3(0.2, 0.2, 0.1), 0.2, Vec3(0.3, 0.3, 0.3), 1),  // a point
      disc(Vec3(0.0, 0.3, 0.4), Vec3(0.3, 0.2, 0.9).normalized(), 0.25, Vec3(0.6, 0.05, 0.05), 2),
      box(Vec3(-0.2, -0.4, -0.1), Vec3(0.2, 0.1, 0.3), Vec3(0.5, 0.5, 0.5))};
  int hits = 0, rays = 0;
  for (const auto& p : prims) {
    const int hits_before = hits;
    const RayPrepared q = prepareRays(p, o);
    for (int k = 0; k < 3000; ++k) {
      const Vec3 target = p.a + 0.6 * Vec3(u(rng), u(rng), u(rng));
      const Vec3 d = (target - o).normalized();
      const double t_max = k % 5 == 0 ? 2.3 : 100.0;  // sometimes cut before the primitive
      Hit ref;
      const bool hit = intersect(p, o, d, t_max, ref);
      double t = -1;
      ASSERT_EQ(hitDistance(q, d, t_max, t), hit) << "primitive " << int(p.kind) << " ray " << k;
      ++rays;
      if (!hit) continue;
      ++hits;
      EXPECT_NEAR(t, ref.t, 1e-9);
      Hit got;
      hitAt(q, d, t, got);
      EXPECT_NEAR(got.t, ref.t, 1e-9);
      EXPECT_LT((got.n - ref.n).norm(), 1e-6);
      EXPECT_LT((got.rgb - ref.rgb).norm(), 1e-12);
      EXPECT_EQ(got.object, ref.object);
    }
    // The span version over a row of rays gives the same distances and marks the same rays.
    std::vector<Vec3> dirs;
    std::vector<double> best, ref_best;
    std::vector<int> winner;
    for (int k = 0; k < 400; ++k) {
      dirs.push_back((p.a + 0.6 * Vec3(u(rng), u(rng), u(rng)) - o).normalized());
      best.push_back(k % 3 == 0 ? 2.3 : 100.0);
      winner.push_back(-1);
    }
    ref_best = best;
    nearestHits(q, dirs.data(), int(dirs.size()), best.data(), winner.data(), 7);
    for (std::size_t k = 0; k < dirs.size(); ++k) {
      double t = -1;
      const bool hit = hitDistance(q, dirs[k], ref_best[k], t);
      EXPECT_EQ(winner[k], hit ? 7 : -1);
      EXPECT_EQ(best[k], hit ? t : ref_best[k]);
    }
    EXPECT_GT(hits - hits_before, 50) << "primitive " << int(p.kind);  // each is hit, and missed
    EXPECT_LT(hits - hits_before, 2900) << "primitive " << int(p.kind);
  }
  EXPECT_EQ(rays, 15000);
}

CameraModel downCamera() {
  CameraModel c;
  c.name = "test";
  c.kind = CameraKind::Event;
  c.width_px = 160;
  c.height_px = 120;
  c.fx_px = c.fy_px = 200;
  c.cx_px = 80;
  c.cy_px = 60;
  c.world_from_camera = lookAt(Vec3(0, 0, 3), Vec3(0, 0, 0), Vec3::UnitX());
  return c;
}

TEST(Renderer, BallOverTheTableSeenFromAbove) {
  const CameraModel cam = downCamera();
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally rally = ballFlight({Vec3(0.3, 0.2, 0.3), Vec3::Zero(), Vec3::Zero()}, 0.01);
  const DynamicScene scene(rally, {}, look);
  std::vector<Primitive> prims;
  scene.primitives(0.0, prims);
  ASSERT_EQ(prims.size(), 1u);
  const auto uv = project(cam, Vec3(0.3, 0.2, 0.3));
  ASSERT_TRUE(uv);
  const PixelRect rect = r.rectOf(prims[0]);
  EXPECT_TRUE(uv->x() > rect.x0 && uv->x() < rect.x1 && uv->y() > rect.y0 && uv->y() < rect.y1);
  const PixelRect all{0, 0, cam.width_px, cam.height_px};
  std::vector<float> img(std::size_t(all.area()));
  r.renderLuma(all, prims, img.data());
  const int cx = int(uv->x()), cy = int(uv->y());
  // The orange ball is brighter than the dark blue table; far from it the background remains.
  EXPECT_GT(img[std::size_t(cy) * cam.width_px + cx],
            2.0f * r.background()[std::size_t(cy) * cam.width_px + cx]);
  EXPECT_FLOAT_EQ(img[5 * std::size_t(cam.width_px) + 5],
                  r.background()[5 * std::size_t(cam.width_px) + 5]);
  // Truth: centre, radius, visibility.
  const BallView v = viewBall(r, scene, 0.0);
  EXPECT_TRUE(v.in_image);
  EXPECT_LT((v.centre_px - *uv).norm(), 1e-9);
  EXPECT_NEAR(v.radius_px, apparentRadius(cam, Vec3(0.3, 0.2, 0.3), kBallRadiusM), 1e-12);
  EXPECT_EQ(v.occluded, 0.0);
}

TEST(Renderer, APrimitiveAtTheCameraPlaneIsBoundedByItsCone) {
  // Spheres reaching the camera's plane (the camera at z = 3 looking down): beside the camera
  // they cover part of the image or none of it, not all of it, and the rectangle still holds
  // every pixel they cover.
  CameraModel cam = downCamera();  // at 640 x 480: the grid's cells small against the image
  cam.width_px = 640;
  cam.height_px = 480;
  cam.fx_px = cam.fy_px = 800;
  cam.cx_px = 320;
  cam.cy_px = 240;
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const PixelRect all{0, 0, cam.width_px, cam.height_px};
  std::vector<float> img(std::size_t(all.area()));
  int partial = 0;
  for (const Vec3& c : {Vec3(1.0, 0.0, 3.0), Vec3(0.0, -1.2, 3.1), Vec3(0.4, 0.0, 2.7),
                        Vec3(0.0, -0.35, 2.72), Vec3(3.0, 0.0, 3.0), Vec3(0.05, 0.0, 3.0)}) {
    const Primitive ball = sphere(c, 0.3, Vec3(1.0, 1.0, 1.0), 0);
    const PixelRect rect = r.rectOf(ball);
    r.renderLuma(all, {ball}, img.data());
    int covered = 0, outside = 0;
    for (int y = 0; y < all.y1; ++y) {
      for (int x = 0; x < all.x1; ++x) {
        const std::size_t k = std::size_t(y) * cam.width_px + x;
        if (img[k] == r.background()[k]) continue;
        ++covered;
        if (x < rect.x0 || x >= rect.x1 || y < rect.y0 || y >= rect.y1) ++outside;
      }
    }
    EXPECT_EQ(outside, 0) << c.transpose();
    if (c.x() == 3.0) {
      EXPECT_TRUE(rect.empty()) << "far beside the camera";
    }
    if (c.x() == 0.05) {
      EXPECT_EQ(rect.area(), all.area()) << "the camera inside the sphere";
    }
    if (covered > 0 && rect.area() < all.area()) ++partial;
  }
  EXPECT_GE(partial, 2);  // bounded, yet seen
}

TEST(Renderer, BallOutlinePixelsBlendByTheShareOfThePixelTheBallCovers) {
  // Against the pixels' areas integrated with 8 x 8 rays each: with the outline's coverage the
  // pixels the outline crosses are far nearer to the integral than sampled at their centres, and
  // the image's centroid follows quarter-pixel moves of the ball.
  CameraModel cam = downCamera();
  cam.fx_px = cam.fy_px = 1000;  // a ball of about 7 px radius
  const LabLook look = labLook('A');
  CameraRenderer r(cam, staticScene(look), look);
  EXPECT_TRUE(r.ballEdgeCoverage());  // the default for an event camera
  const Vec3 l = look.light_dir.normalized();
  const Vec3 p0(0.03, 0.02, 0.3);
  const auto uv0 = project(cam, p0);
  const auto uv1 = project(cam, p0 + Vec3(0.01, 0.0, 0.0));
  ASSERT_TRUE(uv0 && uv1);
  const Vec2 px_per_m = (*uv1 - *uv0) / 0.01;  // image motion of a move along world x
  double err_on = 0, err_off = 0;
  int outline = 0;
  std::vector<Vec2> centroid_on, centroid_off;
  for (const double shift_px : {0.0, 0.25, 0.5}) {
    Primitive ball =
        sphere(p0 + Vec3(shift_px / px_per_m.norm(), 0, 0), kBallRadiusM, look.ball_rgb, 0);
    ball.texture = Texture::BallDots;
    const PixelRect rect = r.rectOf(ball);
    std::vector<float> on(std::size_t(rect.area())), off(on.size());
    r.setBallEdgeCoverage(true);
    r.renderLuma(rect, {ball}, on.data());
    r.setBallEdgeCoverage(false);
    r.renderLuma(rect, {ball}, off.data());
    Vec2 sum_on = Vec2::Zero(), sum_off = Vec2::Zero();
    double w_on = 0, w_off = 0;
    for (int y = rect.y0; y < rect.y1; ++y) {
      for (int x = rect.x0; x < rect.x1; ++x) {
        const std::size_t k = std::size_t((y - rect.y0) * rect.width() + (x - rect.x0));
        const double bg = r.background()[std::size_t(y) * cam.width_px + x];
        double area = 0;
        int covered = 0;
        for (int i = 0; i < 8; ++i) {
          for (int j = 0; j < 8; ++j) {
            const Ray ray = unproject(cam, Vec2(x + (i + 0.5) / 8.0, y + (j + 0.5) / 8.0));
            Hit h;
            if (intersect(ball, ray.origin_m, ray.direction, r.staticDepth(x, y), h)) {
              area += luminance(shade(h, look, l));
              ++covered;
            } else {
              area += bg;
            }
          }
        }
        area /= 64.0;
        if (covered > 3 && covered < 61) {  // the outline crosses the pixel
          err_on += std::abs(on[k] - area);
          err_off += std::abs(off[k] - area);
          ++outline;
        }
        const Vec2 centre(x + 0.5, y + 0.5);
        sum_on += (on[k] - bg) * centre;
        w_on += on[k] - bg;
        sum_off += (off[k] - bg) * centre;
        w_off += off[k] - bg;
      }
    }
    centroid_on.push_back(sum_on / w_on);
    centroid_off.push_back(sum_off / w_off);
  }
  ASSERT_GT(outline, 100);
  EXPECT_LT(err_on, 0.5 * err_off);
  // The centroid moves with the ball (its dots and shading move with it too, so not exactly).
  const Vec2 dir = px_per_m.normalized();
  EXPECT_NEAR((centroid_on[1] - centroid_on[0]).dot(dir), 0.25, 0.08);
  EXPECT_NEAR((centroid_on[2] - centroid_on[0]).dot(dir), 0.5, 0.08);
}

TEST(Primitives, LimbHitIsOnTheSilhouetteNearestTheRay) {
  const Vec3 o(0.0, 0.0, 3.0), c(0.1, -0.05, 0.2);
  Primitive ball = sphere(c, 0.02, Vec3(1, 0.45, 0.05), 7);
  const RayPrepared q = prepareRays(ball, o);
  const Vec3 d = (c + Vec3(0.03, 0.01, 0.0) - o).normalized();  // passes beside the ball
  Hit h;
  limbHit(q, d, h);
  EXPECT_NEAR(h.n.norm(), 1.0, 1e-12);
  EXPECT_NEAR(h.n.dot(d), 0.0, 1e-12);  // perpendicular to the ray
  const Vec3 closest = o + h.t * d;
  EXPECT_NEAR((closest - c).dot(d), 0.0, 1e-12);  // t: the centre's closest approach
  EXPECT_LT(((closest - c).normalized() - h.n).norm(), 1e-12);
  EXPECT_EQ(h.object, 7);
}

TEST(Renderer, WideRowsAndSmallTilesRenderTheSameImage) {
  // Wide rectangles narrow capsules to their chord per row; 16-pixel tiles test every pixel
  // against every primitive. Both must give the same image, with and without lens distortion.
  const LabLook look = labLook('A');
  for (const bool distorted : {false, true}) {
    CameraModel cam = downCamera();
    if (distorted) cam.distortion = RadTan{-0.12, 0.05, 0.001, -0.001};
    const CameraRenderer r(cam, staticScene(look), look);
    std::mt19937_64 gen(distorted ? 2 : 1);
    std::uniform_real_distribution<double> u(-0.6, 0.6), z(0.1, 1.2), rad(0.01, 0.12);
    std::vector<Primitive> prims;
    for (int k = 0; k < 12; ++k) {
      const Vec3 a(u(gen), u(gen), z(gen));
      // Some nearly point-like, some along x or y only, some slanted.
      Vec3 b = a + Vec3(u(gen), u(gen), 0.3 * u(gen));
      if (k % 4 == 1) b = a + Vec3(u(gen), 0, 0);
      if (k % 4 == 2) b = a + Vec3(0, u(gen), 0);
      if (k % 4 == 3) b = a + Vec3(1e-7, 0, 0);
      prims.push_back(capsule(a, b, rad(gen), Vec3(0.8, 0.3, 0.1), k + 1));
    }
    prims.push_back(sphere(Vec3(0.1, -0.2, 0.4), 0.05, Vec3(0.9, 0.4, 0.1), 0));
    const PixelRect all{0, 0, cam.width_px, cam.height_px};
    std::vector<float> wide(std::size_t(all.area()));
    r.renderLuma(all, prims, wide.data());
    std::vector<float> tiled(std::size_t(all.area()));
    std::vector<float> tile(16 * 16);
    for (int y0 = 0; y0 < cam.height_px; y0 += 16) {
      for (int x0 = 0; x0 < cam.width_px; x0 += 16) {
        const PixelRect t{x0, y0, std::min(x0 + 16, cam.width_px),
                          std::min(y0 + 16, cam.height_px)};
        r.renderLuma(t, prims, tile.data());
        for (int y = t.y0; y < t.y1; ++y)
          for (int x = t.x0; x < t.x1; ++x)
            tiled[std::size_t(y) * cam.width_px + x] =
                tile[std::size_t(y - t.y0) * t.width() + (x - t.x0)];
      }
    }
    int covered = 0;
    for (std::size_t i = 0; i < wide.size(); ++i) {
      ASSERT_EQ(wide[i], tiled[i]) << "pixel " << i << (distorted ? " (distorted)" : "");
      covered += wide[i] != r.background()[i];
    }
    EXPECT_GT(covered, 2000);  // the capsules cover a good part of the image
  }
}

TEST(Renderer, BackgroundIsTheNearestStaticHitAlongEachPixelsRay) {
  // The cached ray table and background against unproject() and intersect() at every pixel.
  const LabLook look = labLook('A');
  CameraModel cam = downCamera();
  cam.distortion = RadTan{-0.12, 0.05, 0.001, -0.001};
  cam.world_from_camera = lookAt(Vec3(-2.0, -1.5, 1.9), Vec3(0, 0, 0), Vec3::UnitZ());
  const CameraRenderer r(cam, staticScene(look), look);
  int hit_pixels = 0;
  for (int y = 0; y < cam.height_px; ++y) {
    for (int x = 0; x < cam.width_px; ++x) {
      const Ray ray = unproject(cam, Vec2(x + 0.5, y + 0.5));
      ASSERT_LT((r.rayDirection(x, y) - ray.direction).norm(), 1e-6);
      const Vec3& d = ray.direction;
      Hit best;
      best.t = 1e9;
      bool any = false;
      for (const auto& p : r.staticPrimitives()) {
        Hit h;
        if (intersect(p, ray.origin_m, d, best.t, h)) {
          best = h;
          any = true;
        }
      }
      const std::size_t i = std::size_t(y) * cam.width_px + x;
      // Equal up to the last bits of the ray (its undistortion is started from the neighbour).
      ASSERT_NEAR(r.staticDepth(x, y), any ? best.t : 1e9, 1e-5);
      ASSERT_NEAR(r.background()[i], any ? luminance(shade(best, look)) : 0.0, 1e-6);
      hit_pixels += any;
    }
  }
  EXPECT_EQ(hit_pixels, cam.width_px * cam.height_px);  // inside the cage every ray meets a wall
  // Colour is kept for frame cameras only.
  EXPECT_THROW((void)r.backgroundRgb(), std::logic_error);
  cam.kind = CameraKind::Frame;
  const CameraRenderer f(cam, staticScene(look), look);
  ASSERT_EQ(f.backgroundRgb().size(), 3 * f.background().size());
  EXPECT_EQ(f.background(), r.background());
}

TEST(Renderer, OnePreparedSceneRendersManyRectangles) {
  const CameraModel cam = downCamera();
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  std::vector<Primitive> prims{
      capsule(Vec3(-0.3, -0.2, 0.5), Vec3(0.3, 0.25, 0.8), 0.08, Vec3(0.2, 0.6, 0.3), 1),
      sphere(Vec3(0.05, 0.0, 0.6), 0.1, Vec3(0.9, 0.4, 0.1), 0),
      disc(Vec3(0.2, -0.1, 0.9), Vec3(0, 0, 1), 0.075, Vec3(0.7, 0.1, 0.1), 1)};
  PreparedScene prepared;
  r.prepare(prims, prepared);
  EXPECT_EQ(prepared.prims.size(), prims.size());
  for (const PixelRect rect :
       {PixelRect{0, 0, 160, 120}, PixelRect{40, 30, 130, 100}, PixelRect{70, 50, 86, 66}}) {
    std::vector<float> a(std::size_t(rect.area())), b(a.size());
    r.renderLuma(rect, prepared, a.data());
    r.renderLuma(rect, prims, b.data());
    EXPECT_EQ(a, b);
    // Prepared for that rectangle alone: the same pixels.
    PreparedScene within;
    r.prepare(prims, within, &rect);
    EXPECT_LE(within.prims.size(), prepared.prims.size());
    r.renderLuma(rect, within, b.data());
    EXPECT_EQ(a, b);
  }
}

TEST(Renderer, BallUnderTheTableIsOccluded) {
  const CameraModel cam = downCamera();
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally rally = ballFlight({Vec3(0.3, 0.2, -0.3), Vec3::Zero(), Vec3::Zero()}, 0.01);
  const DynamicScene scene(rally, {}, look);
  EXPECT_EQ(viewBall(r, scene, 0.0).occluded, 1.0);
}

TEST(Truth, ImageVelocityMatchesFiniteDifferences) {
  const CameraModel cam = downCamera();
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally rally = ballFlight({Vec3(-0.3, 0.0, 0.4), Vec3(6, 1, 1), Vec3(0, 100, 0)}, 0.1);
  const DynamicScene scene(rally, {}, look);
  const double t = 0.05, h = 1e-4;
  const Vec2 fd =
      (viewBall(r, scene, t + h).centre_px - viewBall(r, scene, t - h).centre_px) / (2 * h * 1e3);
  EXPECT_LT((viewBall(r, scene, t).velocity_px_per_ms - fd).norm(), 1e-3);
}

TEST(DynamicScene, BallOrientationFollowsTheSpin) {
  const Rally rally = ballFlight({Vec3(0, 0, 0.3), Vec3(1, 0, 3), Vec3(0, 0, 50)}, 0.2);
  const DynamicScene scene(rally, {}, labLook('A'));
  const Mat3 R = scene.ballOrientation(0.0534);
  const double angle = Eigen::AngleAxisd(R).angle();
  EXPECT_NEAR(angle, 50 * 0.0534, 1e-9);  // below pi, no wrap
}

TEST(EventCameraSim, AFlyingBallMakesEventsAlongItsPathAndNothingElse) {
  const CameraModel cam = downCamera();
  const LabLook look = labLook('A');
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally rally = ballFlight({Vec3(-0.4, 0.0, 0.4), Vec3(8, 0.5, 0), Vec3::Zero()}, 0.1);
  const DynamicScene scene(rally, {}, look);
  EventSensorConfig cfg;
  cfg.shot_noise_rate_hz = 0;
  cfg.leak_rate_hz = 0;
  cfg.hot_pixel_fraction = 0;
  const auto rec = simulateEventCamera(r, scene, cfg, 3, 0, 100000);
  ASSERT_GT(rec.events.size(), 200u);
  EXPECT_TRUE(std::is_sorted(rec.events.begin(), rec.events.end(),
                             [](const Event& a, const Event& b) { return a.t_us < b.t_us; }));
  // Every event lies within a few ball radii of the ball's image at its time.
  int far = 0;
  for (const auto& e : rec.events) {
    const BallView v = viewBall(r, scene, double(e.t_us) * 1e-6);
    if ((Vec2(e.x + 0.5, e.y + 0.5) - v.centre_px).norm() > 3 * v.radius_px + 4) ++far;
  }
  EXPECT_LT(far, int(rec.events.size() / 100));
  // 200 Hz trigger: rising and falling edges.
  EXPECT_EQ(rec.triggers.size(), 40u);
  EXPECT_EQ(rec.triggers[0].t_us, 0);
  EXPECT_EQ(rec.triggers[2].t_us, 5000);
  // Deterministic by seed.
  const auto again = simulateEventCamera(r, scene, cfg, 3, 0, 100000);
  EXPECT_EQ(again.events, rec.events);
}

}  // namespace
}  // namespace rallies::sim
