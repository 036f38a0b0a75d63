// Player looks: clothing never takes the ball's orange (ITTF rules), deterministic by seed.
#include <gtest/gtest.h>

#include <random>

#include "rallies/sim/player.hpp"

namespace rallies::sim {
namespace {

bool ballLike(const Vec3& c) {
  const double hi = c.maxCoeff();
  const double lo = c.minCoeff();
  if (hi != c.x() || hi <= 0) return false;
  const double hue = 60.0 * (c.y() - c.z()) / (hi - lo);
  return (hi - lo) / hi > 0.35 && hue >= 10.0 && hue <= 60.0;
}

TEST(PlayerLook, ClothingIsNeverBallColoured) {
  std::mt19937_64 rng(42);
  int orange_free = 0;
  for (int i = 0; i < 3000; ++i) {
    const PlayerLook look = randomPlayerLook(rng);
    EXPECT_FALSE(ballLike(look.shirt_rgb));
    EXPECT_FALSE(ballLike(look.shorts_rgb));
    orange_free += !ballLike(look.shirt_rgb);
  }
  EXPECT_EQ(orange_free, 3000);
  // The ball's own colour is ball-like, so the test above can fail.
  EXPECT_TRUE(ballLike(Vec3(1.0, 0.45, 0.05)));
}

TEST(PlayerLook, DeterministicBySeed) {
  std::mt19937_64 a(7);
  std::mt19937_64 b(7);
  for (int i = 0; i < 10; ++i) {
    const auto la = randomPlayerLook(a);
    const auto lb = randomPlayerLook(b);
    EXPECT_EQ(la.shirt_rgb, lb.shirt_rgb);
    EXPECT_EQ(la.height_m, lb.height_m);
  }
}

}  // namespace
}  // namespace rallies::sim
