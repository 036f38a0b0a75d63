#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/detect/detection.hpp"
#include "rallies/detect/heads.hpp"

namespace rallies::detect {
namespace {

// Intersection area by counting points of a fine grid.
double gridIoU(double x1, double y1, double r1, double x2, double y2, double r2) {
  const double h = 0.01;
  double inter = 0, uni = 0;
  for (double x = -30; x < 30; x += h)
    for (double y = -30; y < 30; y += h) {
      const bool a = std::hypot(x - x1, y - y1) <= r1, b = std::hypot(x - x2, y - y2) <= r2;
      inter += (a && b) ? 1 : 0;
      uni += (a || b) ? 1 : 0;
    }
  return inter / uni;
}

TEST(CircleIoU, KnownCases) {
  EXPECT_DOUBLE_EQ(circleIoU(0, 0, 5, 0, 0, 5), 1.0);
  EXPECT_DOUBLE_EQ(circleIoU(0, 0, 5, 20, 0, 5), 0.0);
  EXPECT_NEAR(circleIoU(1, 2, 4, 1, 2, 8), 0.25, 1e-12);        // concentric: (4 / 8)^2
  EXPECT_NEAR(circleIoU(0, 0, 2, 1, 0, 6), 4.0 / 36.0, 1e-12);  // inside
  EXPECT_DOUBLE_EQ(circleIoU(0, 0, 0, 0, 0, 5), 0.0);
}

TEST(CircleIoU, LensMatchesGridIntegration) {
  for (const auto& [d, r1, r2] : {std::tuple{3.0, 5.0, 5.0}, {6.0, 4.0, 7.0}, {2.5, 3.0, 2.0}}) {
    const double lens = circleIoU(0, 0, r1, d, 0, r2);
    EXPECT_NEAR(lens, gridIoU(0, 0, r1, d, 0, r2), 2e-3) << d << " " << r1 << " " << r2;
    EXPECT_NEAR(lens, circleIoU(d, 0, r2, 0, 0, r1), 1e-12);  // symmetric
  }
}

TEST(SuppressCircles, KeepsTheMostConfidentOfOverlappingCircles) {
  std::vector<Detection> d(4);
  d[0] = {0, 10, 10, 5, 0, 0, 0.5};
  d[1] = {0, 11, 10, 5, 0, 0, 0.9};   // overlaps 0, more confident
  d[2] = {0, 40, 40, 5, 0, 0, 0.3};   // alone
  d[3] = {0, 12, 11, 20, 0, 0, 0.2};  // a large circle holding the centre of the kept one
  const auto kept = suppressCircles(d, 0.3);
  ASSERT_EQ(kept.size(), 2U);
  EXPECT_DOUBLE_EQ(kept[0].confidence, 0.9);
  EXPECT_DOUBLE_EQ(kept[1].confidence, 0.3);
  EXPECT_EQ(suppressCircles(d, 0.3, false).size(), 3U);
}

// Flip averaging: an answer the mirrors confirm overtakes a more confident one they do not find,
// and the list comes back most confident first (callers take the first as the ball).
TEST(FlipAveraging, AveragesWithTheNearestVariantAnswerAndSortsAgain) {
  const Detection clutter{0, 10, 10, 8, 0, 0, 0.6};  // found in the plain crop only
  const Detection ball{0, 50, 40, 8, 2.0, -1.0, 0.5};
  std::vector<std::vector<Detection>> variants(3);
  for (int v = 0; v < 3; ++v) {
    Detection b = ball;
    b.x_px += v == 0 ? 0.4 : -0.2;  // mean x of the four: 50 + (0.4 - 0.2 - 0.2) / 4 = 50
    b.confidence = 0.9;
    variants[std::size_t(v)] = {b, Detection{0, 80, 80, 8, 0, 0, 0.95}};  // far from both
  }
  const auto out = averageFlipVariants({clutter, ball}, variants, 0.3);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[0].x_px, 50.0);
  EXPECT_DOUBLE_EQ(out[0].y_px, 40.0);
  EXPECT_DOUBLE_EQ(out[0].vx_px_per_ms, 2.0);
  EXPECT_DOUBLE_EQ(out[0].confidence, (0.5 + 3 * 0.9) / 4);
  EXPECT_DOUBLE_EQ(out[1].confidence, 0.6);  // no variant answer within 8 px: its own
  // Two answers the averaging brings onto each other: one is kept.
  const Detection a{0, 30, 30, 8, 0, 0, 0.7}, b{0, 39, 30, 8, 0, 0, 0.4};
  const std::vector<std::vector<Detection>> onto(3, {Detection{0, 34, 30, 8, 0, 0, 0.7}});
  EXPECT_EQ(averageFlipVariants({a, b}, onto, 0.3).size(), 1u);
}

TEST(Heads, EncodeDecodeAreInverse) {
  const HeadLayout layout;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(2, 94), ur(3, 25), uv(-4, 4);
  for (int trial = 0; trial < 50; ++trial) {
    BallTarget b{ux(rng), ux(rng) * 0.6, ur(rng), uv(rng), uv(rng), true};
    const auto t = encodeTargets(std::span(&b, 1), 96, 64, layout);
    const auto raw = rawFromTargets(t);
    const auto dets = decodeHeads({raw[0], raw[1]}, 96, 64, layout, 0.5, 100, 200, 1234);
    ASSERT_GE(dets.size(), 1U);
    for (const Detection& d : dets) {
      EXPECT_NEAR(d.x_px, b.x_px + 100, 1e-3);
      EXPECT_NEAR(d.y_px, b.y_px + 200, 1e-3);
      EXPECT_NEAR(d.r_px, b.r_px, 1e-3);
      EXPECT_NEAR(d.vx_px_per_ms, b.vx_px_per_ms, 1e-5);
      EXPECT_NEAR(d.vy_px_per_ms, b.vy_px_per_ms, 1e-5);
      EXPECT_EQ(d.t_us, 1234);
      EXPECT_GT(d.confidence, 0.99);
    }
    EXPECT_EQ(suppressCircles(dets, 0.3).size(), 1U);
  }
}

TEST(Heads, EveryAnchorIsTrainedAndNeighbourCellsAreMarked) {
  const HeadLayout layout;
  std::array<std::array<int, kAnchorsPerHead>, kHeads> used{};
  for (double r = 3; r <= 25; r += 0.5) {
    BallTarget b{30.3, 20.7, r, 1, -1, true};
    const auto t = encodeTargets(std::span(&b, 1), 64, 64, layout);
    for (int h = 0; h < kHeads; ++h) {
      const std::size_t plane = std::size_t(t[h].rows) * t[h].cols;
      for (int a = 0; a < kAnchorsPerHead; ++a) {
        int cells = 0;
        for (std::size_t i = 0; i < plane; ++i) cells += t[h].positive[a * plane + i] > 0 ? 1 : 0;
        if (cells > 0) {
          ++used[h][a];
          EXPECT_EQ(cells, 3) << "head " << h << " anchor " << a << " r " << r;
        }
      }
    }
  }
  for (int h = 0; h < kHeads; ++h)
    for (int a = 0; a < kAnchorsPerHead; ++a) EXPECT_GT(used[h][a], 0) << h << " " << a;
}

TEST(Heads, VelocityMaskFollowsTheTarget) {
  BallTarget b{30, 30, 8, 0, 0, false};
  const auto t = encodeTargets(std::span(&b, 1), 64, 64, HeadLayout{});
  double pos = 0, vel = 0;
  for (int h = 0; h < kHeads; ++h)
    for (std::size_t i = 0; i < t[h].positive.size(); ++i) {
      pos += t[h].positive[i];
      vel += t[h].velocity_mask[i];
    }
  EXPECT_GT(pos, 0);
  EXPECT_EQ(vel, 0);
}

TEST(Heads, BadInputSizeIsAnError) {
  BallTarget b{10, 10, 5};
  EXPECT_THROW(encodeTargets(std::span(&b, 1), 60, 64, HeadLayout{}), Error);
  std::vector<float> wrong(10);
  EXPECT_THROW(decodeHeads({wrong, wrong}, 64, 64, HeadLayout{}, 0.1), Error);
}

}  // namespace
}  // namespace rallies::detect
