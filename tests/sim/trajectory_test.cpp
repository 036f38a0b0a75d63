#include <gtest/gtest.h>

#include <cmath>

#include "rallies/core/error.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/sim/rally.hpp"

namespace rallies::sim {
namespace {

Rally sampleRally() {
  const RallyPreset preset =
      loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/elite.yaml");
  return RallyGenerator(preset, physics::Environment{}, 11).generate(std::size_t{1});
}

TEST(BallTrajectory, SamplesOnAOneMillisecondGrid) {
  const Rally rally = sampleRally();
  const auto& tr = rally.trajectory;
  ASSERT_FALSE(tr.empty());
  const auto& samples = tr.samples();
  ASSERT_GT(samples.size(), 100u);
  EXPECT_NEAR(samples.front().t_s, tr.startTime(), 1e-12);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double k = samples[i].t_s / 1e-3;
    EXPECT_NEAR(k, std::round(k), 1e-6);
    if (i > 0) {
      EXPECT_NEAR(samples[i].t_s - samples[i - 1].t_s, 1e-3, 1e-9);  // no gaps
    }
  }
  EXPECT_LT(tr.endTime() - samples.back().t_s, 1e-3 + 1e-12);
  // Segments start at contacts, in time order, one per contact plus the launch.
  EXPECT_EQ(tr.segments().size(), rally.contacts.size() + 1);
  for (std::size_t i = 0; i < rally.contacts.size(); ++i) {
    const auto& seg = tr.segments()[i + 1];
    EXPECT_DOUBLE_EQ(seg.t0_s, rally.contacts[i].t_s);
    EXPECT_EQ(seg.cause, rally.contacts[i].type);
    EXPECT_EQ((seg.start.v_mps - rally.contacts[i].after.v_mps).norm(), 0.0);
  }
}

TEST(BallTrajectory, StateAtMatchesSamplesAndDirectPropagation) {
  const Rally rally = sampleRally();
  const auto& tr = rally.trajectory;
  for (const auto& s : tr.samples()) {
    const auto x = tr.stateAt(s.t_s);
    // At a contact on the grid the state after the contact is returned.
    const auto& seg = tr.segments()[tr.segmentAt(s.t_s)];
    if (seg.t0_s == s.t_s) continue;
    ASSERT_EQ((x.p_m - s.state.p_m).norm(), 0.0);
    ASSERT_EQ((x.v_mps - s.state.v_mps).norm(), 0.0);
  }
  const physics::Propagator prop(physics::Environment{});
  int checked = 0;
  for (double t = tr.startTime(); t < tr.endTime(); t += 0.0173) {
    const auto& seg = tr.segments()[tr.segmentAt(t)];
    const auto direct = prop.propagate(seg.start, seg.t0_s, t).state;
    const auto x = tr.stateAt(t);
    EXPECT_LT((x.p_m - direct.p_m).norm(), 1e-7) << t;
    EXPECT_LT((x.v_mps - direct.v_mps).norm(), 1e-6) << t;
    EXPECT_LT((x.w_radps - direct.w_radps).norm(), 1e-6) << t;
    ++checked;
  }
  EXPECT_GT(checked, 50);
  // Exactly at a contact: the state after it.
  const auto& c = rally.contacts.at(1);
  EXPECT_LT((tr.stateAt(c.t_s).v_mps - c.after.v_mps).norm(), 1e-12);
  EXPECT_THROW((void)tr.stateAt(tr.endTime() + 0.1), Error);
  EXPECT_THROW((void)tr.stateAt(tr.startTime() - 0.1), Error);
}

TEST(BallTrajectory, ContinuousBetweenSamples) {
  const Rally rally = sampleRally();
  const auto& tr = rally.trajectory;
  // Just before and after a grid sample inside a segment the states agree closely.
  const auto& s = tr.samples()[tr.samples().size() / 2];
  const auto a = tr.stateAt(s.t_s - 1e-7);
  const auto b = tr.stateAt(s.t_s);
  if (tr.segmentAt(s.t_s - 1e-7) == tr.segmentAt(s.t_s)) {
    EXPECT_LT((a.p_m - b.p_m).norm(), 1e-5);
  }
}

// A ball dropped onto the table and one flying into the net: every contact is kept and starts a
// segment, so that the trajectory's state is the propagator's at any time, also between a contact
// and the next grid sample (a trajectory of grid samples alone would fly through the contact
// there).
TEST(BallFlight, KeepsEveryContactAndFollowsThePropagator) {
  const physics::Environment env;
  const physics::Propagator prop(env);
  struct Case {
    physics::BallState s0;
    double duration_s;
    physics::ContactType first;
  };
  const Case cases[] = {
      {{Vec3(0.5, 0.3, 0.2), Vec3(1.0, 0.0, 0.0), Vec3::Zero()}, 0.3, physics::ContactType::Table},
      {{Vec3(-0.05, 0.1, 0.12), Vec3(8.0, 0.0, 0.0), Vec3(0.0, 50.0, 0.0)},
       0.0105,
       physics::ContactType::Net},
  };
  for (const auto& c : cases) {
    const Rally r = ballFlight(c.s0, c.duration_s, env);
    std::vector<physics::ContactEvent> truth;
    (void)prop.propagate(c.s0, 0.0, c.duration_s, &truth);
    ASSERT_FALSE(truth.empty());
    ASSERT_EQ(r.contacts.size(), truth.size());
    EXPECT_EQ(r.contacts.front().type, c.first);
    ASSERT_EQ(r.trajectory.segments().size(), truth.size() + 1);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      EXPECT_NEAR(r.trajectory.segments()[i + 1].t0_s, truth[i].t_s, 1e-9);
      EXPECT_EQ(r.contacts[i].type, truth[i].type);
    }
    EXPECT_DOUBLE_EQ(r.trajectory.endTime(), c.duration_s);
    EXPECT_DOUBLE_EQ(r.trajectory.samples().back().t_s, c.duration_s);  // the end is sampled
    EXPECT_TRUE(r.shots.empty());
    // Just after the first contact, before the next grid sample, and at times all along.
    std::vector<double> times{truth.front().t_s + 1e-5};
    for (double t = 0.0; t <= c.duration_s; t += c.duration_s / 37.0) times.push_back(t);
    for (const double t : times) {
      const auto direct = prop.propagate(c.s0, 0.0, t).state;
      const auto x = r.trajectory.stateAt(t);
      EXPECT_LT((x.p_m - direct.p_m).norm(), 1e-6) << t;
      EXPECT_LT((x.v_mps - direct.v_mps).norm(), 1e-4) << t;
    }
  }
  EXPECT_THROW((void)ballFlight(cases[0].s0, 0.0, env), Error);
}

// A ball let go 0.1 mm above the table meets it slower than the propagator's rest speed and comes
// to rest: the flight ends there, before the time asked for.
TEST(BallFlight, EndsWhereTheBallComesToRest) {
  const physics::Environment env;
  const physics::BallState s0{Vec3(0.5, 0.3, kBallRadiusM + 1e-4), Vec3::Zero(), Vec3::Zero()};
  const Rally r = ballFlight(s0, 0.5, env);
  ASSERT_FALSE(r.contacts.empty());
  EXPECT_EQ(r.contacts.front().type, physics::ContactType::Table);
  EXPECT_LT(r.trajectory.endTime(), 0.01);
  EXPECT_DOUBLE_EQ(r.trajectory.endTime(), r.contacts.back().t_s);
  const auto last = r.trajectory.stateAt(r.trajectory.endTime());
  EXPECT_NEAR(last.p_m.z(), kBallRadiusM, 1e-3);
}

}  // namespace
}  // namespace rallies::sim
