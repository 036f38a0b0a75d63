#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/physics/contact.hpp"
#include "rallies/sim/generator.hpp"

namespace rallies::sim {
namespace {

using physics::ContactType;

RallyPreset preset(const std::string& name) {
  return loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/" + name + ".yaml");
}

/// Rallies shared by several tests (generated once).
const std::vector<Rally>& eliteRallies() {
  static const std::vector<Rally> r =
      RallyGenerator(preset("elite"), physics::Environment{}, 2024).generate(0, 20);
  return r;
}
const std::vector<Rally>& amateurRallies() {
  static const std::vector<Rally> r =
      RallyGenerator(preset("amateur"), physics::Environment{}, 2024).generate(0, 20);
  return r;
}

void expectSameRally(const Rally& a, const Rally& b) {
  ASSERT_EQ(a.shots.size(), b.shots.size());
  for (std::size_t i = 0; i < a.shots.size(); ++i) {
    EXPECT_EQ(a.shots[i].t_s, b.shots[i].t_s);
    EXPECT_EQ(a.shots[i].outcome, b.shots[i].outcome);
    EXPECT_EQ((a.shots[i].velocity_out_mps - b.shots[i].velocity_out_mps).norm(), 0.0);
    EXPECT_EQ((a.shots[i].spin_radps - b.shots[i].spin_radps).norm(), 0.0);
  }
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t i = 0; i < a.contacts.size(); ++i) {
    EXPECT_EQ(a.contacts[i].t_s, b.contacts[i].t_s);
    EXPECT_EQ(a.contacts[i].type, b.contacts[i].type);
  }
  ASSERT_EQ(a.trajectory.samples().size(), b.trajectory.samples().size());
  for (std::size_t i = 0; i < a.trajectory.samples().size(); ++i) {
    ASSERT_EQ((a.trajectory.samples()[i].state.p_m - b.trajectory.samples()[i].state.p_m).norm(),
              0.0);
  }
  EXPECT_EQ(a.end, b.end);
}

TEST(RallyGenerator, ServesFollowTheRules) {
  const physics::Environment env;
  const double net_top = env.table.surface_z_m + env.table.net_height_m;
  int serves = 0;
  for (const auto* set : {&eliteRallies(), &amateurRallies()}) {
    for (const Rally& rally : *set) {
      const Shot& serve = rally.shots.at(0);
      ASSERT_EQ(serve.kind, ShotKind::Serve);
      const double ss = sideSign(serve.hitter);
      // Tossed and hit behind the server's end line, above the table's height.
      EXPECT_GT(ss * serve.hit_m.x(), env.table.halfLength());
      EXPECT_GT(serve.hit_m.z(), env.table.surface_z_m);
      ASSERT_GE(rally.contacts.size(), 3u);
      EXPECT_EQ(rally.contacts[0].type, ContactType::Racket);
      const auto& b1 = rally.contacts[1];
      const auto& b2 = rally.contacts[2];
      EXPECT_EQ(b1.type, ContactType::Table);
      EXPECT_GT(ss * b1.before.p_m.x(), 0.0);  // server's half first
      EXPECT_LT((b1.before.p_m.head<2>() - serve.target_m.head<2>()).norm(), 0.01);
      EXPECT_EQ(b2.type, ContactType::Table);
      EXPECT_LT(ss * b2.before.p_m.x(), 0.0);  // then the receiver's half
      // Over the net between the bounces: bisect the trajectory for x = 0.
      double lo = b1.t_s, hi = b2.t_s;
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        (ss * rally.trajectory.stateAt(mid).p_m.x() > 0 ? lo : hi) = mid;
      }
      EXPECT_GT(rally.trajectory.stateAt(hi).p_m.z() - env.flight.radius_m, net_top);
      ++serves;
    }
  }
  EXPECT_EQ(serves, 40);
}

// The lab is built around the ITTF table: physics with another table size is refused.
TEST(RallyGenerator, RefusesATableOtherThanTheLabs) {
  physics::Environment env;
  env.table.length_m = 3.5;
  EXPECT_THROW(RallyGenerator(preset("elite"), env, 1), Error);
  env.table.net_height_m = 0.3;
  EXPECT_THROW(RallyGenerator(preset("elite"), env, 1), Error);
  // The message names each size that differs and its value, after the source.
  try {
    requireIttfTable(env, "p.yaml");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("p.yaml: table.length_m = 3.5 m (ITTF: 2.74 m), net.height_m = 0.3 m "
                       "(ITTF: 0.1525 m): the simulated lab"),
              std::string::npos)
        << msg;
    EXPECT_EQ(msg.find("width_m"), std::string::npos) << msg;
  }
  EXPECT_NO_THROW(requireIttfTable(physics::Environment{}, "p.yaml"));
  env = physics::Environment{};
  env.table.net_overhang_m = -0.5;
  EXPECT_THROW(physics::validate(env), Error);
}

TEST(RallyGenerator, ServerChangesEveryTwoRallies) {
  const auto& r = eliteRallies();
  EXPECT_EQ(r[0].server, Side::A);
  EXPECT_EQ(r[1].server, Side::A);
  EXPECT_EQ(r[2].server, Side::B);
  EXPECT_EQ(r[3].server, Side::B);
  EXPECT_EQ(r[2].shots[0].hitter, Side::B);
}

TEST(RallyGenerator, ShotsLandOnTargetAndAlternate) {
  const physics::Environment env;
  int returns = 0;
  for (const Rally& rally : eliteRallies()) {
    for (std::size_t i = 0; i < rally.shots.size(); ++i) {
      const Shot& s = rally.shots[i];
      if (i > 0) {
        EXPECT_EQ(s.hitter, opponent(rally.shots[i - 1].hitter));
        EXPECT_GT(s.t_s, rally.shots[i - 1].t_s);
        EXPECT_EQ(rally.shots[i - 1].outcome, Outcome::Returned);
      }
      if (i + 1 < rally.shots.size()) {
        EXPECT_EQ(s.outcome, Outcome::Returned);
      }
      if (s.kind != ShotKind::Return) continue;
      if (s.outcome == Outcome::Returned || s.outcome == Outcome::Missed) {
        EXPECT_EQ(s.landing, ContactType::Table);
        EXPECT_LT((s.landing_m.head<2>() - s.target_m.head<2>()).norm(), 0.01);
        EXPECT_LT(sideSign(s.hitter) * s.landing_m.x(), 0.0);
        EXPECT_GT(s.net_clearance_m, 0.0);
        ++returns;
      }
      // The recorded spin is the launch spin.
      EXPECT_NEAR(s.spin_rps, s.spin_radps.norm() / (2 * kPi), 1e-9);
    }
    EXPECT_EQ(rally.shots.back().outcome == Outcome::Returned, false);
  }
  EXPECT_GT(returns, 50);
}

TEST(RallyGenerator, RacketFollowsTheMirrorLaw) {
  const physics::Environment env;
  const double e = env.racket_contact.restitution;
  const double r = env.flight.radius_m;
  for (const Rally& rally : eliteRallies()) {
    std::size_t hits = 0;
    for (const auto& side : rally.rackets) {
      for (const RacketHit& h : side) {
        ++hits;
        const Shot& shot = rally.shots.at(h.shot);
        EXPECT_EQ(shot.hitter, h.side);
        EXPECT_DOUBLE_EQ(shot.t_s, h.t_s);
        const Vec3& n = h.racket.normal;
        EXPECT_NEAR(n.norm(), 1.0, 1e-12);
        EXPECT_LT((h.racket.centre_m + r * n - shot.hit_m).norm(), 1e-12);
        // The mirror law with this racket reproduces the outgoing velocity.
        const Vec3 v = physics::mirrorLaw(shot.velocity_in_mps, n, h.racket.velocity_mps, e);
        EXPECT_LT((v - shot.velocity_out_mps).norm(), 1e-9);
        // The contact point rolls on the face (no tangential slip).
        const Vec3 slip =
            shot.velocity_out_mps - r * shot.spin_radps.cross(n) - h.racket.velocity_mps;
        EXPECT_LT((slip - n * n.dot(slip)).norm(), 1e-9);
        // The face points back towards the net, at the ball.
        EXPECT_LT(sideSign(h.side) * n.x(), 0.0);
      }
    }
    EXPECT_EQ(hits, rally.shots.size());
    std::size_t racket_contacts = 0;
    double t_prev = -1;
    for (const auto& c : rally.contacts) {
      racket_contacts += c.type == ContactType::Racket;
      EXPECT_GE(c.t_s, t_prev);
      t_prev = c.t_s;
    }
    EXPECT_EQ(racket_contacts, rally.shots.size());
  }
}

TEST(RallyGenerator, DeterministicBySeedAndIndex) {
  const RallyGenerator gen(preset("elite"), physics::Environment{}, 7);
  const auto three = gen.generate(0, 3);
  const auto five = gen.generate(0, 5);
  for (std::size_t k = 0; k < 3; ++k) {
    SCOPED_TRACE(k);
    expectSameRally(three[k], five[k]);
  }
  expectSameRally(gen.generate(std::size_t{4}), five[4]);
  const RallyGenerator again(preset("elite"), physics::Environment{}, 7);
  expectSameRally(again.generate(std::size_t{2}), three[2]);
  const RallyGenerator other(preset("elite"), physics::Environment{}, 8);
  EXPECT_NE(other.generate(std::size_t{2}).shots[0].t_s, three[2].shots[0].t_s);
}

TEST(RallyGenerator, ElitePresetMatchesTheTargets) {
  const RallySummary s = summarize(eliteRallies());
  EXPECT_EQ(s.rallies, 20u);
  EXPECT_GE(s.max_speed_mps, 20.0);
  EXPECT_LE(s.max_speed_mps, 27.0);
  EXPECT_LE(s.max_spin_rps, 160.0);
  EXPECT_GE(s.max_spin_rps, 100.0);
  EXPECT_GE(s.mean_shots, 5.0);
  EXPECT_LE(s.mean_shots, 11.0);
  EXPECT_GT(s.duration_s, 20.0);
}

TEST(RallyGenerator, AmateurPresetIsSlowAndShort) {
  const RallySummary s = summarize(amateurRallies());
  EXPECT_LE(s.max_speed_mps, 8.5);
  EXPECT_GE(s.max_speed_mps, 6.0);
  EXPECT_LE(s.max_spin_rps, 45.0);
  EXPECT_LT(s.mean_shots, summarize(eliteRallies()).mean_shots);
}

TEST(RallyGenerator, RobotPresetCannonHasAFixedLaunch) {
  const RallyPreset p = preset("robot");
  const auto rallies = RallyGenerator(p, physics::Environment{}, 5).generate(0, 12);
  int robot_returns = 0;
  for (const Rally& rally : rallies) {
    ASSERT_GE(rally.shots.size(), 1u);
    ASSERT_LE(rally.shots.size(), 2u);
    const Shot& c = rally.shots[0];
    EXPECT_EQ(c.kind, ShotKind::Cannon);
    EXPECT_EQ(c.hitter, Side::A);
    EXPECT_DOUBLE_EQ(c.t_s, 0.0);
    EXPECT_LT((c.hit_m - p.cannon.position_m).norm(), 1e-12);
    EXPECT_LT((c.velocity_out_mps.normalized() - p.cannon.direction).norm(), 1e-12);
    EXPECT_NEAR(c.speed_mps, 6.5, 0.06);
    EXPECT_TRUE(rally.rackets[0].empty());  // a cannon has no racket
    EXPECT_EQ(c.landing, ContactType::Table);
    EXPECT_GT(c.landing_m.x(), 0.0);
    if (rally.shots.size() == 2) {
      const Shot& r = rally.shots[1];
      EXPECT_EQ(r.kind, ShotKind::Return);
      EXPECT_EQ(r.hitter, Side::B);
      EXPECT_NE(r.outcome, Outcome::Returned);  // the cannon never returns
      EXPECT_EQ(rally.rackets[1].size(), 1u);
      ++robot_returns;
    }
  }
  EXPECT_GE(robot_returns, 8);
}

TEST(RallyGenerator, OutcomesFollowTheConfiguredProbabilities) {
  RallyPreset p = preset("amateur");
  p.max_shots = 100;
  p.outcomes = OutcomeParams{0.2, 0.15, 0.15};
  const auto rallies = RallyGenerator(p, physics::Environment{}, 99).generate(0, 120);
  std::size_t returns = 0, net = 0, out = 0, shots = 0, missed = 0;
  for (const Rally& rally : rallies) {
    for (const Shot& s : rally.shots) {
      ++shots;
      missed += s.outcome == Outcome::Missed;
      if (s.kind != ShotKind::Return) continue;
      ++returns;
      net += s.outcome == Outcome::Net;
      out += s.outcome == Outcome::Out;
      if (s.outcome == Outcome::Net) {
        EXPECT_EQ(s.landing, ContactType::Net);
      }
      if (s.outcome == Outcome::Out) {
        EXPECT_EQ(s.landing, ContactType::Floor);
        EXPECT_LT(sideSign(s.hitter) * s.landing_m.x(), 0.0);  // crossed the net first
      }
    }
    const Outcome last = rally.shots.back().outcome;
    EXPECT_EQ(rally.end, last == Outcome::Net   ? RallyEnd::Net
                         : last == Outcome::Out ? RallyEnd::Out
                                                : RallyEnd::Miss);
  }
  ASSERT_GT(returns, 80u);
  const double f_net = double(net) / double(returns);
  const double f_out = double(out) / double(returns);
  const double f_miss = double(missed) / double(shots);
  EXPECT_GT(f_net, 0.07);
  EXPECT_LT(f_net, 0.25);
  EXPECT_GT(f_out, 0.07);
  EXPECT_LT(f_out, 0.25);
  EXPECT_GT(f_miss, 0.10);
  EXPECT_LT(f_miss, 0.35);
}

TEST(RallyGenerator, MaxShotsEndsTheRally) {
  RallyPreset p = preset("elite");
  p.max_shots = 3;
  p.outcomes = OutcomeParams{0.0, 0.0, 0.0};
  const auto rallies = RallyGenerator(p, physics::Environment{}, 3).generate(0, 4);
  for (const Rally& rally : rallies) {
    EXPECT_LE(rally.shots.size(), 3u);
    if (rally.shots.size() == 3) {
      EXPECT_EQ(rally.end, RallyEnd::MaxShots);
      EXPECT_EQ(rally.shots.back().outcome, Outcome::Missed);
    }
  }
}

TEST(RallyGenerator, BallEndsOnTheFloorOrAtRest) {
  const physics::Environment env;
  for (const Rally& rally : eliteRallies()) {
    const auto end = rally.trajectory.stateAt(rally.trajectory.endTime());
    const bool on_floor = rally.contacts.back().type == ContactType::Floor;
    EXPECT_TRUE(on_floor || end.v_mps.norm() < 1.0 ||
                rally.trajectory.endTime() - rally.shots.back().t_s > 2.9);
    if (on_floor) {
      EXPECT_NEAR(end.p_m.z(), env.table.floor_z_m + env.flight.radius_m, 1e-6);
    }
  }
}

}  // namespace
}  // namespace rallies::sim
