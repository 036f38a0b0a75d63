// Statistics of binary event crops on hand-made crops with known answers.
#include <cmath>

#include <gtest/gtest.h>

#include "rallies/eval/crop_stats.hpp"

namespace rallies::eval {
namespace {

/// Every pixel whose centre lies within `r` of the segment from `a` to `b`.
io::EventCrop sweptDisc(const Vec2& a, const Vec2& b, double r) {
  io::EventCrop crop;
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  for (int row = 0; row < io::kCropSizePx; ++row) {
    for (int c = 0; c < io::kCropSizePx; ++c) {
      const Vec2 p(c, row);
      const double s = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
      if ((p - (a + s * ab)).norm() <= r) crop.set(c, row);
    }
  }
  crop.centre_px = b;
  return crop;
}

TEST(CropStats, FilledDiscIsAllInside) {
  for (const double r : {4.0, 6.0, 8.0}) {
    const io::EventCrop disc = sweptDisc(Vec2(33.3, 29.6), Vec2(33.3, 29.6), r);
    const CropStats s = cropStats(disc);
    EXPECT_NEAR(s.active_px, kPi * r * r, 0.12 * kPi * r * r) << r;
    ASSERT_TRUE(s.inside_share);
    EXPECT_DOUBLE_EQ(*s.inside_share, 1.0);
    EXPECT_EQ(s.motion, MotionSource::CentreOffset);
    ASSERT_TRUE(s.trail_px);
    EXPECT_EQ(*s.trail_px, 0.0);  // nothing behind the disc
  }
}

TEST(CropStats, StreakGivesItsLength) {
  const Vec2 d = Vec2(std::cos(0.5), std::sin(0.5));
  for (const double length : {4.0, 10.0, 18.0}) {
    const Vec2 c = Vec2(31, 31) + 6.0 * d;  // moved from the crop centre along d
    const io::EventCrop streak = sweptDisc(c - length * d, c, 8.0);
    const CropStats s = cropStats(streak);
    EXPECT_EQ(s.motion, MotionSource::CentreOffset);
    EXPECT_NEAR(s.offset_px, 6.0, 1e-12);
    ASSERT_TRUE(s.trail_px);
    EXPECT_NEAR(*s.trail_px, length, 1.0) << length;
    // Disc over disc plus the swept band.
    ASSERT_TRUE(s.inside_share);
    EXPECT_NEAR(*s.inside_share, kPi * 64 / (kPi * 64 + 16 * length), 0.04) << length;
    // The same with the direction given.
    EXPECT_NEAR(*cropStats(streak, d).trail_px, *s.trail_px, 1e-12);
  }
}

TEST(CropStats, PrincipalAxisWhenTheLabelSitsOnTheCropCentre) {
  const Vec2 d = Vec2(-0.6, 0.8);
  const Vec2 c(31.2, 30.9);
  const io::EventCrop streak = sweptDisc(c - 14.0 * d, c, 8.0);
  const CropStats s = cropStats(streak);
  EXPECT_EQ(s.motion, MotionSource::PrincipalAxis);
  EXPECT_GT(s.direction.dot(d), 0.99);  // oriented with the trail behind
  ASSERT_TRUE(s.trail_px);
  EXPECT_NEAR(*s.trail_px, 14.0, 1.0);
}

TEST(CropStats, StrayPixelsDoNotMoveTheTrail) {
  const Vec2 d = Vec2(1, 0);
  const Vec2 c(36, 31);
  io::EventCrop streak = sweptDisc(c - 6.0 * d, c, 8.0);
  const double clean = *cropStats(streak).trail_px;
  streak.set(4, 31);  // two noise pixels far behind, in the corridor
  streak.set(6, 33);
  EXPECT_NEAR(*cropStats(streak).trail_px, clean, 1.0);  // the rank moves by two pixels
}

TEST(CropStats, EmptyCropHasNoShareAndNoTrail) {
  io::EventCrop empty;
  empty.centre_px = Vec2(31, 31);
  const CropStats s = cropStats(empty);
  EXPECT_EQ(s.active_px, 0);
  EXPECT_FALSE(s.inside_share);
  EXPECT_FALSE(s.trail_px);
  EXPECT_EQ(s.motion, MotionSource::None);
  const SetSummary sum = summarise({s, cropStats(sweptDisc(Vec2(35, 31), Vec2(35, 31), 8))});
  EXPECT_EQ(sum.crops, 2u);
  EXPECT_EQ(sum.empty_crops, 1u);
  EXPECT_EQ(sum.without_direction, 1u);
  EXPECT_EQ(sum.inside_share.n, 1u);
}

TEST(Quantiles, InterpolateLikeNumpy) {
  const Quantiles q = quantiles({4, 1, 3, 2});
  EXPECT_EQ(q.n, 4u);
  EXPECT_DOUBLE_EQ(q.q25, 1.75);
  EXPECT_DOUBLE_EQ(q.median, 2.5);
  EXPECT_DOUBLE_EQ(q.q75, 3.25);
  EXPECT_DOUBLE_EQ(q.mean, 2.5);
  EXPECT_EQ(quantiles({}).n, 0u);
  EXPECT_DOUBLE_EQ(quantiles({7}).median, 7.0);
}

}  // namespace
}  // namespace rallies::eval
