// The bracketed root finder shared by the contact search and the shot solver.
#include <cmath>

#include <gtest/gtest.h>

#include "rallies/physics/root.hpp"

namespace rallies::physics {
namespace {

TEST(IllinoisRoot, FindsTheCubeRootOfTwoFromEitherSide) {
  const double root = std::cbrt(2.0);
  int calls = 0;
  const auto rising = [&](double x) {
    ++calls;
    return x * x * x - 2.0;
  };
  const double b = illinoisRoot(rising, 0.0, 3.0, rising(0.0), rising(3.0), 1e-13);
  EXPECT_NEAR(b, root, 1e-12);
  EXPECT_GE(rising(b), 0.0);  // the bracket end on g(b)'s side
  EXPECT_LT(calls, 40);       // superlinear, not bisection's ~45
  const auto falling = [](double x) { return 2.0 - x * x * x; };
  const double b2 = illinoisRoot(falling, 0.0, 3.0, falling(0.0), falling(3.0), 1e-13);
  EXPECT_NEAR(b2, root, 1e-12);
  EXPECT_LE(falling(b2), 0.0);
}

TEST(IllinoisRoot, StopsAtTheToleranceAndKeepsTheFarSide) {
  // A flat-then-steep function where plain regula falsi stalls on one end.
  const auto g = [](double x) { return std::exp(20.0 * (x - 0.9)) - 1.0; };
  const double b = illinoisRoot(g, 0.0, 1.0, g(0.0), g(1.0), 1e-9);
  EXPECT_NEAR(b, 0.9, 1e-8);
  EXPECT_GE(g(b), 0.0);
  // A bracket narrower than the tolerance is returned unchanged.
  EXPECT_EQ(illinoisRoot(g, 0.9, 0.9 + 1e-12, g(0.9), g(0.9 + 1e-12), 1e-9), 0.9 + 1e-12);
}

TEST(IllinoisRoot, ZeroAtTheFarEndIsTheRoot) {
  const auto g = [](double x) { return x - 1.0; };
  EXPECT_DOUBLE_EQ(illinoisRoot(g, 0.0, 1.0, g(0.0), g(1.0), 1e-12), 1.0);
}

}  // namespace
}  // namespace rallies::physics
