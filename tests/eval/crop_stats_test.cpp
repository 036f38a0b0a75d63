// Statistics of binary event crops on hand-made crops with known answers.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "rallies/core/error.hpp"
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

/// Pixels whose centre lies between radii r0 and r1 of `c`, ahead of it along d when only_ahead.
io::EventCrop annulus(const Vec2& c, double r0, double r1, const Vec2& d, bool only_ahead) {
  io::EventCrop crop;
  for (int row = 0; row < io::kCropSizePx; ++row) {
    for (int col = 0; col < io::kCropSizePx; ++col) {
      const Vec2 q = Vec2(col, row) - c;
      if (q.norm() < r0 || q.norm() > r1) continue;
      if (only_ahead && q.dot(d) <= 0) continue;
      crop.set(col, row);
    }
  }
  crop.centre_px = c;
  return crop;
}

TEST(CropStats, RingAndCrescentGiveTheirLeadAndFrontShare) {
  const Vec2 d(0.8, 0.6);
  const Vec2 c = Vec2(31, 31) + 5.0 * d;
  // A ring on the disc's edge: reaches the front, as much ahead as behind.
  const CropStats ring = cropStats(annulus(c, 7.5, 8.5, d, false));
  ASSERT_TRUE(ring.lead_px && ring.front_share && ring.best_disc_along_px);
  EXPECT_NEAR(*ring.lead_px, 0.0, 0.7);
  EXPECT_NEAR(*ring.front_share, 0.5, 0.05);
  // A ring two pixels further out, and only its front half: beyond the disc, all ahead, and the
  // best-placed disc moves forward to hold it.
  const CropStats crescent = cropStats(annulus(c, 9.5, 10.5, d, true));
  ASSERT_TRUE(crescent.lead_px && crescent.best_disc_along_px);
  EXPECT_NEAR(*crescent.lead_px, 2.0, 0.7);
  EXPECT_FALSE(crescent.front_share);  // nothing within 9 px of the centre
  EXPECT_GT(*crescent.best_disc_along_px, 1.5);
  const CropStats inner = cropStats(annulus(c, 2.0, 6.0, d, true));
  ASSERT_TRUE(inner.lead_px && inner.front_share);
  EXPECT_NEAR(*inner.lead_px, -2.0, 0.7);  // stops short of the disc's front
  EXPECT_DOUBLE_EQ(*inner.front_share, 1.0);
  const SetSummary sum = summarise({ring, crescent, inner});
  EXPECT_EQ(sum.lead_px.n, 3u);
  EXPECT_EQ(sum.front_share.n, 2u);
  EXPECT_NEAR(sum.lead_px.median, *ring.lead_px, 1e-12);
}

TEST(AlignedMean, PutsEachCropInTheFrameOfItsMotion) {
  // One active pixel 3 px ahead of and 2 px beside the ball, for two motion directions: both land
  // in the same cell.
  std::vector<io::EventCrop> crops;
  std::vector<CropStats> stats;
  for (const Vec2& d : {Vec2(1, 0), Vec2(0, -1)}) {
    io::EventCrop crop;
    crop.centre_px = Vec2(31, 31) + 6.0 * d;
    const Vec2 n(-d.y(), d.x());
    const Vec2 p = crop.centre_px + 3.0 * d + 2.0 * n;
    crop.set(int(std::lround(p.x())), int(std::lround(p.y())));
    stats.push_back(cropStats(crop));
    crops.push_back(crop);
  }
  io::EventCrop still;  // on the crop centre, one pixel: no direction, left out
  still.centre_px = Vec2(31, 31);
  still.set(31, 31);
  crops.push_back(still);
  stats.push_back(cropStats(still));
  const AlignedMean m = alignedMean(crops, stats, 5);
  EXPECT_EQ(m.crops, 2u);
  ASSERT_EQ(m.share.size(), 121u);
  double total = 0;
  for (const double v : m.share) total += v;
  EXPECT_DOUBLE_EQ(m.at(3, 2), 1.0);
  EXPECT_DOUBLE_EQ(total, 1.0);
  EXPECT_DOUBLE_EQ(alignedDistance(m, m), 0.0);
  AlignedMean empty = m;
  std::fill(empty.share.begin(), empty.share.end(), 0.0);
  EXPECT_NEAR(alignedDistance(m, empty), 1.0 / 121.0, 1e-15);
  EXPECT_THROW(alignedMean(crops, {}, 5), Error);
  EXPECT_THROW(alignedMean(crops, stats, 0), Error);
  EXPECT_THROW(alignedDistance(m, alignedMean(crops, stats, 4)), Error);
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
