// Rebound cases against hand-derived values of Nakashima's model, rolling vs sliding, energy.
#include <random>

#include <gtest/gtest.h>

#include "rallies/physics/contact.hpp"

namespace rallies::physics {
namespace {

constexpr double kR = 0.02;
const ContactParams kParams{0.9, 0.2};  // e, mu

BallState ball(const Vec3& v, const Vec3& w) {
  return BallState{Vec3(0, 0, kR), v, w};
}

TEST(Rebound, NoSpinVerticalDropKeepsDirectionAndScalesSpeed) {
  // GIVEN a ball falling straight down without spin WHEN it bounces THEN v_z+ = -e v_z, no spin.
  const auto r = rebound(ball({0, 0, -3}, Vec3::Zero()), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_NEAR(r.after.v_mps.z(), 2.7, 1e-12);
  EXPECT_NEAR(r.after.v_mps.head<2>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.after.w_radps.norm(), 0.0, 1e-12);
}

TEST(Rebound, PureTopspinSliding) {
  // v = (5, 0, -3), w = (0, 100, 0): slip v_s = v_x - r w_y = 5 - 2 = 3 m/s;
  // alpha = mu (1 + e) |v_z| / |v_s| = 0.2 * 1.9 * 3 / 3 = 0.38 < 0.4 (sliding);
  // v_x+ = 5 - 0.38 * 3 = 3.86; v_z+ = 2.7; w_y+ = 100 + 1.5 * 0.38 / 0.02 * 3 = 185.5.
  const auto r = rebound(ball({5, 0, -3}, {0, 100, 0}), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_FALSE(r.rolling);
  EXPECT_NEAR(r.alpha, 0.38, 1e-12);
  EXPECT_NEAR(r.after.v_mps.x(), 3.86, 1e-12);
  EXPECT_NEAR(r.after.v_mps.y(), 0.0, 1e-12);
  EXPECT_NEAR(r.after.v_mps.z(), 2.7, 1e-12);
  EXPECT_NEAR(r.after.w_radps.y(), 185.5, 1e-9);
  EXPECT_NEAR(r.after.w_radps.x(), 0.0, 1e-12);
}

TEST(Rebound, PureBackspinSliding) {
  // w = (0, -100, 0): v_s = 5 + 2 = 7; alpha = 1.14 / 7; v_x+ = 5 - alpha * 7 = 3.86 (the sliding
  // friction impulse mu (1 + e) |v_z| does not depend on the slip); w_y+ = -100 + 75 alpha * 7
  // = -100 + 85.5 = -14.5.
  const auto r = rebound(ball({5, 0, -3}, {0, -100, 0}), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_FALSE(r.rolling);
  EXPECT_NEAR(r.alpha, 1.14 / 7.0, 1e-12);
  EXPECT_NEAR(r.after.v_mps.x(), 3.86, 1e-12);
  EXPECT_NEAR(r.after.w_radps.y(), -14.5, 1e-9);
}

TEST(Rebound, SidespinAboutTheNormalDoesNotChangeTheBounce) {
  // Spin about the contact normal gives no slip: same velocities as without spin, w_z kept.
  const auto a = rebound(ball({5, 1, -3}, {0, 0, 300}), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  const auto b = rebound(ball({5, 1, -3}, Vec3::Zero()), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_LT((a.after.v_mps - b.after.v_mps).norm(), 1e-12);
  EXPECT_NEAR(a.after.w_radps.z(), 300.0, 1e-12);
}

TEST(Rebound, SidespinAboutTheFlightAxisDeflectsSideways) {
  // w = (100, 0, 0) on a ball moving along +x: v_s = (v_x, v_y + r w_x) = (5, 2); the friction
  // impulse opposes the slip, so the ball leaves with v_y < 0.
  const auto r = rebound(ball({5, 0, -3}, {100, 0, 0}), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_LT(r.after.v_mps.y(), 0.0);
  const double alpha = 0.2 * 1.9 * 3.0 / std::sqrt(29.0);
  EXPECT_NEAR(r.after.v_mps.y(), -alpha * 2.0, 1e-12);
  EXPECT_NEAR(r.after.v_mps.x(), 5.0 - alpha * 5.0, 1e-12);
}

TEST(Rebound, SmallSlipRollsAndLeavesWithoutSlip) {
  // v = (1, 0, -3), no spin: alpha would be 1.14 > 0.4, so the contact rolls: v_x+ = 0.6 and
  // w_y+ = 1.5 * 0.4 / 0.02 * 1 = 30, and the contact point velocity v_x - r w_y is then zero.
  const auto r = rebound(ball({1, 0, -3}, Vec3::Zero()), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_TRUE(r.rolling);
  EXPECT_NEAR(r.alpha, 0.4, 1e-15);
  EXPECT_NEAR(r.after.v_mps.x(), 0.6, 1e-12);
  EXPECT_NEAR(r.after.w_radps.y(), 30.0, 1e-9);
  EXPECT_NEAR(r.after.v_mps.x() - kR * r.after.w_radps.y(), 0.0, 1e-12);
}

TEST(Rebound, LargeSlipSlidesAndKeepsSlipDirection) {
  const auto r = rebound(ball({8, 0, -1}, {0, -300, 0}), Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_FALSE(r.rolling);
  const double slip_after = r.after.v_mps.x() - kR * r.after.w_radps.y();
  EXPECT_GT(slip_after, 0.0);  // still slipping forwards, reduced
  EXPECT_LT(slip_after, 8.0 + kR * 300.0);
}

TEST(Rebound, EnergyNeverIncreases) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 20000; ++i) {
    const Vec3 n = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Vec3 surface_v = 3.0 * Vec3(u(rng), u(rng), u(rng));
    Vec3 v_rel = 10.0 * Vec3(u(rng), u(rng), u(rng));
    if (v_rel.dot(n) > 0) v_rel -= 2.0 * v_rel.dot(n) * n;  // approaching
    const Vec3 w = 800.0 * Vec3(u(rng), u(rng), u(rng));
    const ContactParams p{0.5 * (u(rng) + 1.0), 0.5 * (u(rng) + 1.0)};
    BallState b{Vec3::Zero(), v_rel + surface_v, w};
    const auto r = rebound(b, n, surface_v, p, kR);
    BallState rel_before{Vec3::Zero(), v_rel, w};
    BallState rel_after{Vec3::Zero(), r.after.v_mps - surface_v, r.after.w_radps};
    EXPECT_LE(kineticEnergyPerKg(rel_after, kR), kineticEnergyPerKg(rel_before, kR) * (1 + 1e-12))
        << "case " << i;
  }
}

TEST(Rebound, TiltedSurfaceEqualsRotatedTable) {
  // The model is frame-independent: a bounce on a surface with normal R e_z equals the rotated
  // bounce on the table.
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const BallState b = ball({4, -1, -3}, {50, 120, -30});
  const auto flat = rebound(b, Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  const BallState rb{R * b.p_m, R * b.v_mps, R * b.w_radps};
  const auto tilted = rebound(rb, R * Vec3::UnitZ(), Vec3::Zero(), kParams, kR);
  EXPECT_LT((tilted.after.v_mps - R * flat.after.v_mps).norm(), 1e-12);
  EXPECT_LT((tilted.after.w_radps - R * flat.after.w_radps).norm(), 1e-9);
}

TEST(Racket, StationaryRacketFacingTheBallReflectsWithRestitution) {
  RacketState racket;
  racket.normal = -Vec3::UnitX();
  const BallState b{Vec3::Zero(), Vec3(10, 0, 0), Vec3::Zero()};
  const auto r = racketRebound(b, racket, ContactParams{0.8, 0.3}, kR);
  EXPECT_NEAR(r.after.v_mps.x(), -8.0, 1e-12);
  EXPECT_NEAR(mirrorLaw(b.v_mps, racket.normal, Vec3::Zero(), 0.8).x(), -8.0, 1e-12);
}

TEST(Racket, MovingRacketAddsItsVelocity) {
  // In the racket frame the ball arrives at 10 + 5 = 15 m/s and leaves at 0.8 * 15 = 12 m/s, so in
  // the world it leaves at -12 - 5 = -17 m/s.
  RacketState racket;
  racket.normal = -Vec3::UnitX();
  racket.velocity_mps = Vec3(-5, 0, 0);
  const BallState b{Vec3::Zero(), Vec3(10, 0, 0), Vec3::Zero()};
  const auto r = racketRebound(b, racket, ContactParams{0.8, 0.3}, kR);
  EXPECT_NEAR(r.after.v_mps.x(), -17.0, 1e-12);
  EXPECT_NEAR(mirrorLaw(b.v_mps, racket.normal, racket.velocity_mps, 0.8).x(), -17.0, 1e-12);
}

TEST(Racket, BrushingUpwardsGivesTopspinOnAReturn) {
  // A racket moving up (+z) and forwards (-x) hits a ball coming along +x: the friction on the
  // ball's face drags the contact point up, giving topspin for the return direction (-x), which
  // is w_y < 0.
  RacketState racket;
  racket.normal = -Vec3::UnitX();
  racket.velocity_mps = Vec3(-6, 0, 8);
  const BallState b{Vec3::Zero(), Vec3(8, 0, 0), Vec3::Zero()};
  const auto r = racketRebound(b, racket, ContactParams{0.85, 0.25}, kR);
  EXPECT_LT(r.after.w_radps.y(), 0.0);
  EXPECT_GT(r.after.v_mps.z(), 0.0);
}

}  // namespace
}  // namespace rallies::physics
