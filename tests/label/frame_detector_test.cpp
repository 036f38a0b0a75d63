// The frame-camera ball detector on synthetic Bayer frames with a ball at a known place.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/label/frame_detector.hpp"

namespace rallies::label {
namespace {

constexpr int kW = 320;
constexpr int kH = 240;

CameraModel camera() {
  CameraModel c;
  c.name = "fi_test";
  c.kind = CameraKind::Frame;
  c.width_px = kW;
  c.height_px = kH;
  c.fx_px = c.fy_px = 1000;
  c.cx_px = kW / 2.0;
  c.cy_px = kH / 2.0;
  return c;
}

struct Disc {
  Vec2 centre;
  double radius;
  Vec3 rgb;
  double stretch = 1.0;  ///< > 1: an ellipse elongated along x
};

/// A 12-bit Bayer frame (black level 64) of a grey background with discs, 4 x 4 supersampled.
std::vector<std::uint16_t> bayerFrame(const std::vector<Disc>& discs,
                                      const std::string& pattern = "RGGB",
                                      Vec3 background = Vec3(0.25, 0.22, 0.2)) {
  std::vector<std::uint16_t> f(std::size_t(kW) * kH);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const char ch = pattern[std::size_t(2 * (y & 1) + (x & 1))];
      const int c = ch == 'R' ? 0 : ch == 'G' ? 1 : 2;
      double sum = 0;
      for (int sy = 0; sy < 4; ++sy) {
        for (int sx = 0; sx < 4; ++sx) {
          const Vec2 q(x + (sx + 0.5) / 4, y + (sy + 0.5) / 4);
          double v = background(c);
          for (const auto& d : discs) {
            const Vec2 e = q - d.centre;
            if (std::hypot(e.x() / d.stretch, e.y()) <= d.radius) v = d.rgb(c);
          }
          sum += v;
        }
      }
      f[std::size_t(y) * kW + x] = std::uint16_t(std::lround(64 + sum / 16 * (4095 - 64)));
    }
  }
  return f;
}

BayerFormat format(const std::string& pattern = "RGGB") {
  return BayerFormat{kW, kH, 12, pattern, 64.0};
}

const Vec3 kOrange(1.0, 0.45, 0.05);

TEST(FrameDetector, FindsTheBallCentreToSubpixelAccuracyForEveryBayerPattern) {
  for (const std::string pattern : {"RGGB", "BGGR", "GRBG", "GBRG"}) {
    FrameBallDetector det(camera(), format(pattern), {});
    const Disc ball{Vec2(101.3, 77.8), 6.0, kOrange};
    (void)det.detect(bayerFrame({}, pattern));  // background first: the ball then moves in
    const auto found = det.detect(bayerFrame({ball}, pattern));
    ASSERT_EQ(found.size(), 1u) << pattern;
    EXPECT_LT((found[0].centre_px - ball.centre).norm(), 0.15) << pattern;
    EXPECT_NEAR(found[0].radius_px, 6.0, 1.0) << pattern;
    EXPECT_GT(found[0].circularity, 0.7) << pattern;
  }
}

TEST(FrameDetector, FillsTheDotsOfADottedBall) {
  FrameBallDetector det(camera(), format(), {});
  const Vec2 c(140.6, 100.2);
  const Vec3 dark(0.04, 0.03, 0.03);
  // Dots of 1.5 px radius inside the ball and on its silhouette, symmetric about the centre.
  const std::vector<Disc> ball{{c, 8.0, kOrange},
                               {c + Vec2(3, 2), 1.5, dark},
                               {c - Vec2(3, 2), 1.5, dark},
                               {c + Vec2(7.5, 0), 1.5, dark},
                               {c - Vec2(7.5, 0), 1.5, dark}};
  (void)det.detect(bayerFrame({}));
  const auto found = det.detect(bayerFrame(ball));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - c).norm(), 0.2);
  EXPECT_NEAR(found[0].radius_px, 8.0, 1.0);
}

TEST(FrameDetector, AnExpectedRadiusNarrowsTheSizeTest) {
  FrameBallDetector det(camera(), format(), {});
  const auto frame = bayerFrame({{Vec2(100, 100), 6.0, kOrange}});
  (void)det.detect(bayerFrame({}));
  EXPECT_EQ(det.detect(frame, std::nullopt, 6.0).size(), 1u);
  (void)det.detect(bayerFrame({}));
  EXPECT_TRUE(det.detect(frame, std::nullopt, 12.0).empty());
}

TEST(FrameDetector, IgnoresOtherColours) {
  FrameBallDetector det(camera(), format(), {});
  (void)det.detect(bayerFrame({}));
  const auto found = det.detect(bayerFrame(
      {{Vec2(100, 80), 6, Vec3(0.1, 0.3, 0.9)}, {Vec2(200, 80), 6, Vec3(0.9, 0.9, 0.9)}}));
  EXPECT_TRUE(found.empty());
}

TEST(FrameDetector, MotionFilterRejectsAStationaryOrangeBall) {
  FrameBallDetector det(camera(), format(), {});
  const Disc floor_ball{Vec2(60, 200), 5.0, kOrange};
  const Disc flying{Vec2(150, 60), 6.0, kOrange};
  (void)det.detect(bayerFrame({floor_ball}));
  const auto found = det.detect(bayerFrame({floor_ball, flying}));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - flying.centre).norm(), 0.2);
  EXPECT_EQ(det.stats().rejected_motion, 1u);
  FrameDetectorConfig off;
  off.motion_filter = false;
  FrameBallDetector both(camera(), format(), off);
  (void)both.detect(bayerFrame({floor_ball}));
  EXPECT_EQ(both.detect(bayerFrame({floor_ball, flying})).size(), 2u);
}

TEST(FrameDetector, TheFirstFrameOnlyPrimesTheMotionFilter) {
  FrameBallDetector det(camera(), format(), {});
  const auto frame = bayerFrame({{Vec2(100, 100), 6.0, kOrange}});
  EXPECT_TRUE(det.detect(frame).empty());
  det.reset();
  EXPECT_TRUE(det.detect(frame).empty());
  EXPECT_EQ(det.detect(frame, std::nullopt, std::nullopt, false).size(), 1u);
}

TEST(FrameDetector, RejectsElongatedAndImplausiblySizedBlobs) {
  FrameBallDetector det(camera(), format(), {});
  (void)det.detect(bayerFrame({}));
  const auto found = det.detect(bayerFrame({{Vec2(80, 120), 5, kOrange, 5.0},  // a stripe
                                            {Vec2(220, 120), 60, kOrange}}));  // too big
  EXPECT_TRUE(found.empty());
  EXPECT_EQ(det.stats().rejected_shape, 2u);
  const auto [lo, hi] = det.radiusRange();
  EXPECT_NEAR(lo, 0.6 * 1000 * 0.02 / 9.0, 1e-9);
  EXPECT_NEAR(hi, 1.4 * 1000 * 0.02 / 0.5, 1e-9);
}

TEST(FrameDetector, SearchesOnlyTheRegionOfInterest) {
  FrameBallDetector det(camera(), format(), {});
  const Disc ball{Vec2(250.4, 60.6), 6.0, kOrange};
  (void)det.detect(bayerFrame({}));
  const auto frame = bayerFrame({ball});
  EXPECT_TRUE(det.detect(frame, PixelBox{0, 0, 120, 120}).empty());
  (void)det.detect(bayerFrame({}));
  const auto found = det.detect(frame, PixelBox{211, 21, 291, 101});  // odd offsets are aligned
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - ball.centre).norm(), 0.15);
  EXPECT_LT(det.stats().pixels_processed, 3u * kW * kH);
}

TEST(FrameDetector, RejectsBadInput) {
  FrameBallDetector det(camera(), format(), {});
  std::vector<std::uint16_t> wrong(100);
  EXPECT_THROW(det.detect(wrong), Error);
  EXPECT_THROW(FrameBallDetector(camera(), BayerFormat{kW, kH, 12, "RGBG", 64}, {}), Error);
  EXPECT_THROW(FrameBallDetector(camera(), BayerFormat{kW + 1, kH, 12, "RGGB", 64}, {}), Error);
  FrameDetectorConfig bad;
  bad.hue_min = 50;
  bad.hue_max = 10;
  EXPECT_THROW(FrameBallDetector(camera(), format(), bad), Error);
}

}  // namespace
}  // namespace rallies::label
