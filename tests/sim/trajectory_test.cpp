#include <gtest/gtest.h>

#include <cmath>

#include "rallies/core/error.hpp"
#include "rallies/sim/generator.hpp"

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

}  // namespace
}  // namespace rallies::sim
