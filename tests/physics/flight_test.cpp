// Free flight against analytic solutions, and the propagator's contact handling.
#include <cmath>

#include <gtest/gtest.h>

#include "rallies/core/error.hpp"
#include "rallies/physics/propagator.hpp"

namespace rallies::physics {
namespace {

FlightParams dragOnly(double k) {
  FlightParams f;
  f.gravity_mps2 = 0.0;
  f.k_drag_per_m = k;
  f.k_magnus = 0.0;
  return f;
}

TEST(Flight, QuadraticDragMatchesAnalyticSolution) {
  // dv/dt = -k v^2 along x: v(t) = v0 / (1 + k v0 t), x(t) = ln(1 + k v0 t) / k.
  const double k = 0.14, v0 = 25.0;
  BallState s{Vec3::Zero(), Vec3(v0, 0, 0), Vec3::Zero()};
  const auto f = dragOnly(k);
  for (int i = 0; i < 500; ++i) s = rk4Step(f, s, 1e-3);
  const double t = 0.5;
  EXPECT_NEAR(s.v_mps.x(), v0 / (1 + k * v0 * t), 1e-9);
  EXPECT_NEAR(s.p_m.x(), std::log(1 + k * v0 * t) / k, 1e-9);
}

TEST(Flight, GravityOnlyIsAParabola) {
  FlightParams f = dragOnly(0.0);
  f.gravity_mps2 = 9.81;
  BallState s{Vec3(0, 0, 1), Vec3(3, 1, 4), Vec3(10, 20, 30)};
  for (int i = 0; i < 300; ++i) s = rk4Step(f, s, 1e-3);
  EXPECT_NEAR(s.p_m.x(), 0.9, 1e-12);
  EXPECT_NEAR(s.p_m.y(), 0.3, 1e-12);
  EXPECT_NEAR(s.p_m.z(), 1 + 4 * 0.3 - 0.5 * 9.81 * 0.09, 1e-12);
}

TEST(Flight, TopspinMakesTheBallDip) {
  FlightParams f;
  const BallState top{Vec3::Zero(), Vec3(10, 0, 0), Vec3(0, 300, 0)};
  const BallState back{Vec3::Zero(), Vec3(10, 0, 0), Vec3(0, -300, 0)};
  EXPECT_LT(acceleration(f, top).z(), -f.gravity_mps2);
  EXPECT_GT(acceleration(f, back).z(), -f.gravity_mps2);
}

TEST(Flight, SpinDecaysExponentially) {
  FlightParams f;
  f.spin_decay_per_s = 2.0;
  BallState s{Vec3::Zero(), Vec3(5, 0, 1), Vec3(0, 100, 0)};
  for (int i = 0; i < 1000; ++i) s = rk4Step(f, s, 1e-3);
  EXPECT_NEAR(s.w_radps.y(), 100.0 * std::exp(-2.0), 1e-8);
}

Environment tableOnlyEnv() {
  return Environment{};
}

TEST(Propagator, BounceInsideAStepAgreesWithAMicrosecondReference) {
  // The bounce point with 1 ms steps must agree with a 1 us-step integration within 0.1 mm, for
  // bounces at many phases within the step.
  PropagatorOptions coarse;
  coarse.contacts = maskOf(ContactType::Table);
  PropagatorOptions fine = coarse;
  fine.max_step_s = 1e-6;
  const Propagator pc(tableOnlyEnv(), coarse);
  const Propagator pf(tableOnlyEnv(), fine);
  for (int k = 0; k < 10; ++k) {
    const BallState s{Vec3(-1.2, 0.1, 0.30 + 0.0137 * k), Vec3(7.0, 0.3, 1.0), Vec3(20, 150, -40)};
    const auto a = pc.untilContact(s, 0.0, 1.0, maskOf(ContactType::Table));
    const auto b = pf.untilContact(s, 0.0, 1.0, maskOf(ContactType::Table));
    ASSERT_EQ(a.stop, Stop::Contact);
    ASSERT_EQ(b.stop, Stop::Contact);
    EXPECT_LT((a.contact.before.p_m - b.contact.before.p_m).norm(), 1e-4) << k;
    EXPECT_NEAR(a.contact.t_s, b.contact.t_s, 1e-5) << k;
    EXPECT_NEAR(a.contact.before.p_m.z(), kBallRadiusM, 1e-9);
    EXPECT_LT((a.state.v_mps - b.state.v_mps).norm(), 1e-3);
  }
}

TEST(Propagator, BounceOnAStepBoundaryIsHandledLikeOneInside) {
  // Vertical drop without drag from 0.02 + h: contact at t = sqrt(2 h / g). Choose h so that t is
  // exactly 100 ms (a step boundary with 1 ms steps) and slightly off it.
  Environment env;
  env.flight.k_drag_per_m = 0.0;
  PropagatorOptions opt;
  opt.contacts = maskOf(ContactType::Table);
  const Propagator p(env, opt);
  for (const double t_c : {0.100, 0.1000004, 0.0999996, 0.1005}) {
    const double h = 0.5 * env.flight.gravity_mps2 * t_c * t_c;
    const BallState s{Vec3(0.5, 0, kBallRadiusM + h), Vec3::Zero(), Vec3::Zero()};
    std::vector<ContactEvent> events;
    const auto r = p.propagate(s, 0.0, t_c + 0.01, &events);
    ASSERT_EQ(events.size(), 1u) << t_c;
    EXPECT_NEAR(events[0].t_s, t_c, 1e-9) << t_c;
    EXPECT_NEAR(events[0].after.v_mps.z(), env.table_contact.restitution * 9.81 * t_c, 1e-7);
    // After the bounce the ball rises as a parabola from the table.
    const double v_up = env.table_contact.restitution * 9.81 * t_c;
    EXPECT_NEAR(r.state.p_m.z(), kBallRadiusM + v_up * 0.01 - 0.5 * 9.81 * 1e-4, 1e-9);
  }
}

TEST(Propagator, BallBesideTheTableFallsToTheFloor) {
  const Propagator p{Environment{}};
  const BallState s{Vec3(0.5, 1.2, 0.3), Vec3(0, 0, 0), Vec3::Zero()};
  const auto r = p.untilContact(s, 0.0, 2.0, kStaticContacts);
  ASSERT_EQ(r.stop, Stop::Contact);
  EXPECT_EQ(r.contact.type, ContactType::Floor);
  EXPECT_NEAR(r.contact.before.p_m.z(), -0.76 + kBallRadiusM, 1e-9);
}

// A start slightly inside the table (an estimate that a measurement pulled past the contact
// height), moving down, bounces at once instead of passing through the table; moving up, or
// beside the table, it flies on.
TEST(Propagator, AStartJustInsideTheTableMovingDownBouncesAtOnce) {
  const Propagator p{Environment{}};
  const double z_in = kBallRadiusM - 0.004;  // 4 mm below the contact height (surface at 0)
  std::vector<ContactEvent> events;
  const BallState down{Vec3(0.8, 0.2, z_in), Vec3(-4, 0, -2), Vec3::Zero()};
  const auto r = p.propagate(down, 1.0, 1.01, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, ContactType::Table);
  EXPECT_DOUBLE_EQ(events[0].t_s, 1.0);
  EXPECT_GT(events[0].after.v_mps.z(), 0.0);
  EXPECT_GT(r.state.p_m.z(), z_in);  // it rose
  // The same contact as a start just above it one microstep earlier would have had.
  const BallState above{Vec3(0.8, 0.2, kBallRadiusM + 1e-9), Vec3(-4, 0, -2), Vec3::Zero()};
  std::vector<ContactEvent> ref;
  (void)p.propagate(above, 1.0, 1.01, &ref);
  ASSERT_EQ(ref.size(), 1u);
  EXPECT_NEAR(events[0].after.v_mps.z(), ref[0].after.v_mps.z(), 1e-6);
  events.clear();
  const BallState up{Vec3(0.8, 0.2, z_in), Vec3(-4, 0, 2), Vec3::Zero()};
  EXPECT_LT(p.propagate(up, 1.0, 1.005, &events).state.v_mps.z(), 2.0);
  EXPECT_TRUE(events.empty());
  const BallState beside{Vec3(0.8, 0.9, z_in), Vec3(0, 0, -2), Vec3::Zero()};  // off the side
  (void)p.propagate(beside, 1.0, 1.005, &events);
  EXPECT_TRUE(events.empty());
}

TEST(Propagator, LowBallHitsTheNetFaceAndComesBack) {
  const Propagator p{Environment{}};
  const BallState s{Vec3(-1.0, 0.0, 0.08), Vec3(8, 0, 0.5), Vec3::Zero()};
  const auto r = p.untilContact(s, 0.0, 1.0, maskOf(ContactType::Net));
  ASSERT_EQ(r.stop, Stop::Contact);
  EXPECT_EQ(r.contact.type, ContactType::Net);
  EXPECT_NEAR(r.contact.before.p_m.x(), -kBallRadiusM, 1e-8);
  EXPECT_LT(r.state.v_mps.x(), 0.0);
  EXPECT_LT(std::abs(r.state.v_mps.x()), 0.2 * 8.0);
}

TEST(Propagator, BallClippingTheNetTopIsDeflectedUpwards) {
  const Propagator p{Environment{}};
  // Centre passes 1.5 cm above the top band: it touches (radius 2 cm) where the centre is
  // sqrt(0.02^2 - 0.015^2) = 1.32 cm before the net plane.
  const BallState s{Vec3(-0.06, 0.0, 0.1525 + 0.015), Vec3(6, 0, 0), Vec3::Zero()};
  const auto r = p.untilContact(s, 0.0, 0.2, maskOf(ContactType::Net));
  ASSERT_EQ(r.stop, Stop::Contact);
  EXPECT_EQ(r.contact.type, ContactType::Net);
  const double dz = r.contact.before.p_m.z() - 0.1525;  // slightly below 1.5 cm: gravity
  EXPECT_NEAR(dz, 0.015, 1e-3);
  EXPECT_NEAR(r.contact.before.p_m.x(), -std::sqrt(0.02 * 0.02 - dz * dz), 1e-8);
  EXPECT_GT(r.state.v_mps.z(), 0.0);
  EXPECT_LT(r.state.v_mps.x(), 6.0);
}

TEST(Propagator, BallOutsideTheNetPostsPassesBy) {
  const Propagator p{Environment{}};
  const BallState s{Vec3(-0.5, 1.2, 0.05), Vec3(6, 0, 0.5), Vec3::Zero()};
  std::vector<ContactEvent> events;
  p.propagate(s, 0.0, 0.15, &events);
  EXPECT_TRUE(events.empty());
}

TEST(Propagator, PropagateIsAdditiveInTime) {
  const Propagator p{Environment{}};
  const BallState s{Vec3(-1.3, 0.2, 0.35), Vec3(6.5, -0.4, 0.8), Vec3(30, 120, 10)};
  const auto once = p.propagate(s, 0.0, 0.4);
  const auto half = p.propagate(s, 0.0, 0.2);
  const auto twice = p.propagate(half.state, 0.2, 0.4);
  EXPECT_LT((once.state.p_m - twice.state.p_m).norm(), 1e-6);
}

TEST(Propagator, ABallThatMeetsTheNetSlowlyDropsOffIt) {
  // Into the net's face at 0.3 m/s: the soft net (e = 0.15) sends it back at 4.5 cm/s, below the
  // rest speed. The net is upright, so the ball does not rest on it: it falls and bounces on.
  const Environment env;
  const Propagator p(env);
  const double r = env.flight.radius_m;
  const BallState s{Vec3(-0.03, 0.3, 0.08), Vec3(0.3, 0, 0), Vec3::Zero()};
  std::vector<ContactEvent> events;
  const auto res = p.propagate(s, 0.0, 3.0, &events);
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[0].type, ContactType::Net);
  EXPECT_LT(events[0].after.v_mps.x(), 0.0);  // it leaves the net
  EXPECT_NEAR(-events[0].after.v_mps.x(), PropagatorOptions{}.rest_speed_mps, 1e-9);
  EXPECT_EQ(events[1].type, ContactType::Table);
  EXPECT_NE(res.stop, Stop::Rest) << "stopped at the net";
  EXPECT_LT(res.state.p_m.x(), -r);  // on the near side of the net, on the table
}

TEST(Propagator, RepeatedBouncesComeToRest) {
  PropagatorOptions opt;
  opt.contacts = maskOf(ContactType::Table);
  Environment env;
  env.table_contact.restitution = 0.85;
  const Propagator p(env, opt);
  const BallState s{Vec3(0.3, 0, 0.3), Vec3::Zero(), Vec3::Zero()};
  std::vector<ContactEvent> events;
  const auto r = p.propagate(s, 0.0, 30.0, &events);
  EXPECT_EQ(r.stop, Stop::Rest);
  EXPECT_GT(events.size(), 5u);
  for (std::size_t i = 1; i < events.size(); ++i) {
    EXPECT_LT(events[i].after.v_mps.z(), events[i - 1].after.v_mps.z());
  }
}

TEST(Environment, YamlOverridesAndValidation) {
  const auto env =
      parseEnvironment("flight:\n  k_drag_per_m: 0.12\ntable:\n  restitution: 0.9\n", "test.yaml");
  EXPECT_DOUBLE_EQ(env.flight.k_drag_per_m, 0.12);
  EXPECT_DOUBLE_EQ(env.table_contact.restitution, 0.9);
  const auto errorOf = [](const std::string& yaml, const std::string& source) {
    try {
      (void)parseEnvironment(yaml, source);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(errorOf("table:\n  restitution: 1.4\n", "bad.yaml")
                .find("bad.yaml:2: table.restitution: value 1.4 out of range"),
            std::string::npos);
  EXPECT_NE(errorOf("flight:\n  k_drag_per_m: 3\n", "drag.yaml")
                .find("drag.yaml:2: flight.k_drag_per_m: value 3 out of range"),
            std::string::npos);
  EXPECT_NE(errorOf("flight:\n  k_drag: 0.12\n", "typo.yaml").find("unknown key 'k_drag'"),
            std::string::npos);
  // Table and net sizes: a table one can play on, with the key's line.
  EXPECT_NE(errorOf("table:\n  length_m: 0.05\n", "t.yaml")
                .find("t.yaml:2: table.length_m: value 0.05 out of range"),
            std::string::npos);
  EXPECT_NE(errorOf("net:\n  height_m: 5\n", "n.yaml").find("n.yaml:2: net.height_m"),
            std::string::npos);
  EXPECT_DOUBLE_EQ(parseEnvironment("table:\n  length_m: 1.8\n", "mini.yaml").table.length_m, 1.8);
  EXPECT_THROW((void)loadEnvironment("/nonexistent/physics.yaml"), Error);
}

TEST(Environment, TheShippedPhysicsFileHoldsTheDefaults) {
  // configs/physics.yaml is what `rallies physics fit --out-config` wrote; the compiled defaults
  // must be the same constants, or a run with the file and one without would differ.
  const Environment file =
      loadEnvironment(std::string(RALLIES_SOURCE_DIR) + "/configs/physics.yaml");
  const Environment defaults;
  EXPECT_EQ(file.flight.k_drag_per_m, defaults.flight.k_drag_per_m);
  EXPECT_EQ(file.flight.k_magnus, defaults.flight.k_magnus);
  EXPECT_EQ(file.table_contact.restitution, defaults.table_contact.restitution);
  EXPECT_EQ(file.table_contact.friction, defaults.table_contact.friction);
  // The detector data's file pins other constants (the former calibration), the rest as defaults.
  const Environment pinned =
      loadEnvironment(std::string(RALLIES_SOURCE_DIR) + "/configs/physics_detector_data.yaml");
  EXPECT_NE(pinned.flight.k_magnus, defaults.flight.k_magnus);
  EXPECT_EQ(pinned.flight.gravity_mps2, defaults.flight.gravity_mps2);
  EXPECT_EQ(pinned.net_face.restitution, defaults.net_face.restitution);
}

}  // namespace
}  // namespace rallies::physics
