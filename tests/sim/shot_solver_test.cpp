#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rallies/sim/shot_solver.hpp"

namespace rallies::sim {
namespace {

constexpr double kRps = 2.0 * kPi;

/// Height of the ball centre where it crosses x = 0, found on the real propagator (independent
/// of the solver's own crossing search): bisection on propagate().
double centreHeightAtNet(const physics::Propagator& prop, const physics::BallState& s,
                         double t_end) {
  double lo = 0, hi = t_end;
  const double x0 = s.p_m.x();
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    const double x = prop.propagate(s, 0.0, mid).state.p_m.x();
    if ((x > 0) == (x0 > 0)) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return prop.propagate(s, 0.0, hi).state.p_m.z();
}

struct Case {
  double speed_mps;
  ShotSpin spin;
};

TEST(ShotSolver, LandsOnTargetAndClearsTheNet) {
  const physics::Environment env;
  const ShotSolver solver(env);
  const physics::Propagator prop(env);
  const double net_top = env.table.surface_z_m + env.table.net_height_m;
  const std::vector<Case> cases = {
      {8.0, {}},                                // flat
      {10.0, {-25.0 * kRps, 0, 0}},             // backspin
      {15.0, {20.0 * kRps, 60.0 * kRps, 0}},    // sidespin
      {22.0, {120.0 * kRps, 0, 0}},             // fast topspin
      {25.0, {140.0 * kRps, -20.0 * kRps, 0}},  // fastest topspin
  };
  const Vec3 hit(-1.9, 0.2, 0.35);
  const Vec2 target(1.0, -0.3);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.speed_mps);
    const auto sol = solver.solveLanding(hit, target, c.speed_mps, c.spin);
    ASSERT_TRUE(sol.has_value());
    EXPECT_NEAR(sol->launch.v_mps.norm(), c.speed_mps, 1e-9);
    EXPECT_NEAR((sol->launch.w_radps - c.spin.world(sol->azimuth_rad)).norm(), 0.0, 1e-12);
    // The real propagator (table, net and floor) agrees: the first contact is the table at the
    // target, with no net touch on the way.
    const auto first = prop.untilContact(sol->launch, 0.0, 3.0, physics::kStaticContacts);
    ASSERT_EQ(first.stop, physics::Stop::Contact);
    EXPECT_EQ(first.contact.type, physics::ContactType::Table);
    EXPECT_LT((first.contact.before.p_m.head<2>() - target).norm(), 0.01);
    const double z_net = centreHeightAtNet(prop, sol->launch, first.t_s);
    EXPECT_GT(z_net - env.flight.radius_m, net_top);
    EXPECT_NEAR(sol->net_clearance_m, z_net - env.flight.radius_m - net_top, 1e-6);
  }
}

TEST(ShotSolver, TopspinNeedsAHigherLaunchThanBackspin) {
  const ShotSolver solver(physics::Environment{});
  const Vec3 hit(-1.8, 0.0, 0.3);
  const auto top = solver.solveLanding(hit, {1.0, 0.0}, 12.0, {60.0 * kRps, 0, 0});
  const auto back = solver.solveLanding(hit, {1.0, 0.0}, 12.0, {-30.0 * kRps, 0, 0});
  ASSERT_TRUE(top && back);
  EXPECT_GT(top->elevation_rad, back->elevation_rad + 0.05);
}

TEST(ShotSolver, NetPointShotHitsTheNet) {
  const physics::Environment env;
  const ShotSolver solver(env);
  const physics::Propagator prop(env);
  const auto sol = solver.solveNetPoint({1.8, -0.1, 0.3}, {0.2, 0.08}, 14.0, {50.0 * kRps, 0, 0});
  ASSERT_TRUE(sol.has_value());
  EXPECT_NEAR(sol->reached_m.y(), 0.2, 1e-3);
  EXPECT_NEAR(sol->reached_m.z(), 0.08, 1e-3);
  EXPECT_LT(sol->net_clearance_m, 0.0);
  const auto first = prop.untilContact(sol->launch, 0.0, 3.0, physics::kStaticContacts);
  EXPECT_EQ(first.contact.type, physics::ContactType::Net);
}

TEST(ShotSolver, ServeBouncesOnBothHalves) {
  const physics::Environment env;
  const ShotSolver solver(env);
  const physics::Propagator prop(env);
  const Vec3 hit(-1.55, 0.3, 0.25);
  const auto sol = solver.solveServe(hit, {-1.2, 0.2}, 0.7, {-50.0 * kRps, 0, 0}, 3.0, 12.0);
  ASSERT_TRUE(sol.has_value());
  EXPECT_NEAR(sol->second_bounce_m.x(), 0.7, 0.01);
  EXPECT_GT(sol->net_clearance_m, 0.0);
  const auto b1 = prop.untilContact(sol->shot.launch, 0.0, 3.0, physics::kStaticContacts);
  ASSERT_EQ(b1.contact.type, physics::ContactType::Table);
  EXPECT_LT((b1.contact.before.p_m.head<2>() - Vec2(-1.2, 0.2)).norm(), 0.01);
  const auto b2 = prop.untilContact(b1.state, b1.t_s, b1.t_s + 3.0, physics::kStaticContacts);
  ASSERT_EQ(b2.contact.type, physics::ContactType::Table);
  EXPECT_NEAR(b2.contact.before.p_m.x(), 0.7, 0.01);
}

TEST(ShotSolver, UnreachableTargetHasNoSolution) {
  const ShotSolver solver(physics::Environment{});
  EXPECT_FALSE(solver.solveLanding({-2.5, 0, 0.2}, {1.2, 0}, 2.0, {}).has_value());
  EXPECT_LT(solver.reach({-2.5, 0, 0.2}, {1.2, 0}, 2.0, {}), 3.7);
}

TEST(ShotSolver, SpinFrameTurnsWithTheAzimuth) {
  const ShotSpin top{10.0, 0, 0};
  EXPECT_NEAR((top.world(0.0) - Vec3(0, 10, 0)).norm(), 0, 1e-12);   // +x: w_y > 0
  EXPECT_NEAR((top.world(kPi) - Vec3(0, -10, 0)).norm(), 0, 1e-12);  // -x: w_y < 0
  EXPECT_NEAR((ShotSpin{0, 5.0, 0}.world(1.0) - Vec3(0, 0, 5)).norm(), 0, 1e-12);
}

}  // namespace
}  // namespace rallies::sim
