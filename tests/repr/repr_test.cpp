// Event windows, surfaces of active events, crops, occupancy: against brute-force computations.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/repr/event_window.hpp"
#include "rallies/repr/surface.hpp"

namespace rallies::repr {
namespace {

std::vector<Event> randomStream(std::size_t n, int w, int h, double rate_per_us,
                                std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::exponential_distribution<double> gap(rate_per_us);
  std::uniform_int_distribution<int> ux(0, w - 1), uy(0, h - 1), up(0, 1);
  std::vector<Event> ev;
  double t = 1000;
  for (std::size_t i = 0; i < n; ++i) {
    t += gap(rng);
    ev.push_back(
        {TimeUs(t), std::uint16_t(ux(rng)), std::uint16_t(uy(rng)), std::int16_t(up(rng))});
  }
  return ev;
}

TEST(EventWindow, SlidesOverChunksLikeABruteForceFilter) {
  const auto ev = randomStream(60000, 64, 48, 0.5, 1);
  EventWindow win(5000);
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<std::size_t> chunk(1, 3000);
  std::size_t fed = 0;
  for (TimeUs t = 2000; t < ev.back().t_us; t += 2500) {
    while (fed < ev.size() && ev[fed].t_us <= t + 10000) {
      const std::size_t n = std::min(chunk(rng), ev.size() - fed);
      win.accept(std::span(ev).subspan(fed, n));
      fed += n;
    }
    const auto got = win.advanceTo(t);
    std::vector<Event> want;
    for (const auto& e : ev)
      if (e.t_us > t - 5000 && e.t_us <= t) want.push_back(e);
    ASSERT_EQ(got.size(), want.size()) << t;
    ASSERT_TRUE(std::equal(got.begin(), got.end(), want.begin())) << t;
  }
  EXPECT_THROW(win.advanceTo(0), Error);
  const Event old{0, 1, 1, 1};
  EXPECT_THROW(win.accept(std::span(&old, 1)), Error);
  EXPECT_THROW(EventWindow(0), Error);
}

// Compaction may empty the buffer (every event passed, then an empty chunk): the time order is
// still checked against the newest event accepted.
TEST(EventWindow, KeepsTheTimeOrderAcrossACompaction) {
  std::vector<Event> ev;
  for (int i = 0; i < 5000; ++i) ev.push_back({TimeUs(i), 1, 1, 1});
  EventWindow win(1000);
  win.accept(ev);
  EXPECT_TRUE(win.advanceTo(100000).empty());  // every event passed
  win.accept({});                              // compacts the passed events away
  const Event older{4000, 2, 2, 0};
  EXPECT_THROW(win.accept(std::span(&older, 1)), Error);
  const Event newer{100500, 2, 2, 0};
  win.accept(std::span(&newer, 1));
  EXPECT_EQ(win.advanceTo(101000).size(), 1u);
}

TEST(Surface, HoldsTheDecayedLatestTimestampPerPolarity) {
  SurfaceConfig c;
  c.width_px = 8;
  c.height_px = 6;
  SurfaceBuilder b(c);
  const std::vector<Event> ev{
      {1000, 2, 3, 1}, {3000, 2, 3, 1}, {3500, 2, 3, 0}, {5000, 7, 5, 0}, {6500, 1, 1, 1}};
  b.build(ev, 6000);
  EXPECT_FLOAT_EQ(b.at(1, 2, 3), 1.0f - 3000.0f / 5000.0f);  // the latest ON event wins
  EXPECT_FLOAT_EQ(b.at(0, 2, 3), 1.0f - 2500.0f / 5000.0f);
  EXPECT_FLOAT_EQ(b.at(0, 7, 5), 0.8f);
  EXPECT_EQ(b.at(1, 1, 1), 0.0f);  // after t_ref
  EXPECT_EQ(b.at(1, 0, 0), 0.0f);
  EXPECT_EQ(b.touched(), 3u);
  // The next window clears what this one set.
  b.build(std::span(ev).subspan(4, 1), 7000);
  EXPECT_EQ(b.at(1, 2, 3), 0.0f);
  EXPECT_FLOAT_EQ(b.at(1, 1, 1), 0.9f);
  // Exponential decay.
  c.decay = Decay::Exponential;
  SurfaceBuilder e(c);
  e.build(ev, 6000);
  EXPECT_FLOAT_EQ(e.at(1, 2, 3), float(std::exp(-3000.0 / 5000.0)));
  const Event outside{5000, 8, 0, 1};
  EXPECT_THROW(b.build(std::span(&outside, 1), 6000), Error);
}

TEST(Surface, HalfPrecisionMatchesFloat) {
  EXPECT_EQ(toHalf(1.0f), 0x3C00);
  EXPECT_EQ(toHalf(0.5f), 0x3800);
  EXPECT_EQ(toHalf(-2.0f), 0xC000);
  EXPECT_EQ(toHalf(65504.0f), 0x7BFF);
  EXPECT_EQ(toHalf(0.0f), 0x0000);
  EXPECT_EQ(fromHalf(toHalf(5.960464477539063e-8f)), 5.960464477539063e-8f);  // smallest subnormal
  for (float f = 0.0f; f <= 1.0f; f += 0.001f)
    EXPECT_NEAR(fromHalf(toHalf(f)), f, 0.0005f * std::max(f, 0.001f) + 1e-7f);
  SurfaceConfig c;
  c.width_px = 64;
  c.height_px = 48;
  const auto ev = randomStream(3000, 64, 48, 1.0, 4);
  SurfaceBuilder f32(c), f16(c, true);
  const TimeUs t = ev[2000].t_us;
  f32.build(ev, t);
  f16.build(ev, t);
  EXPECT_TRUE(f16.data().empty());
  for (int ch = 0; ch < 2; ++ch)
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x) ASSERT_NEAR(f16.at(ch, x, y), f32.at(ch, x, y), 1e-3);
}

TEST(Surface, CropsAndDownsampledCropsAgreeWithTheFullSurface) {
  SurfaceConfig c;
  c.width_px = 64;
  c.height_px = 48;
  const auto ev = randomStream(4000, 64, 48, 1.0, 5);
  const TimeUs t = ev[3000].t_us;
  SurfaceBuilder full(c);
  full.build(ev, t);
  const auto crop = surfaceCrop(ev, t, c, 10, 6, 20, 16);
  for (int ch = 0; ch < 2; ++ch)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 20; ++x)
        ASSERT_EQ(crop[std::size_t(ch * 320 + y * 20 + x)], full.at(ch, 10 + x, 6 + y));
  // Factor 2: the latest timestamp of each block, i.e. the block's largest value.
  const auto half = surfaceCrop(ev, t, c, 8, 8, 10, 8, 2);
  for (int ch = 0; ch < 2; ++ch)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 10; ++x) {
        float m = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx)
            m = std::max(m, full.at(ch, 8 + 2 * x + dx, 8 + 2 * y + dy));
        ASSERT_FLOAT_EQ(half[std::size_t(ch * 80 + y * 10 + x)], m);
      }
  EXPECT_THROW(surfaceCrop(ev, t, c, 0, 0, 0, 4), Error);
}

TEST(Occupancy, MarksPixelsWithAnyRecentEvent) {
  const std::vector<Event> ev{{100, 3, 2, 0}, {900, 4, 2, 1}, {1500, 5, 2, 1}, {2100, 6, 2, 0}};
  const auto occ = occupancy(ev, 2000, 1000, 2, 1, 6, 3);  // (1000, 2000]
  std::vector<std::uint8_t> want(18, 0);
  want[1 * 6 + 3] = 1;  // x = 5, y = 2
  EXPECT_EQ(occ, want);
  EXPECT_THROW(occupancy(ev, 2000, 0, 0, 0, 4, 4), Error);
}

}  // namespace
}  // namespace rallies::repr
