// The EKF, its initialisation and the predictions, against flights simulated with the same model.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/track/ekf.hpp"
#include "rallies/track/init.hpp"
#include "rallies/track/prediction.hpp"
#include "rallies/track/tracker.hpp"

namespace rallies::track {
namespace {

physics::BallState serve() {
  physics::BallState s;
  s.p_m = Vec3(-1.4, 0.1, 0.30);
  s.v_mps = Vec3(7.0, -0.4, 1.5);
  s.w_radps = Vec3(20.0, 120.0, -30.0);  // bounces at x = 0.93 after 0.40 s
  return s;
}

TEST(TransitionJacobian, IsExactForGravityAlone) {
  physics::Environment env;
  env.flight.k_drag_per_m = 0;
  env.flight.k_magnus = 0;
  const physics::Propagator prop(env);
  physics::BallState s;
  s.p_m = Vec3(0, 0, 1.0);
  s.v_mps = Vec3(2, 1, 0.5);
  const Mat9 F = transitionJacobian(prop, s, 0.0, 0.05);
  Mat9 expected = Mat9::Identity();
  expected.block<3, 3>(0, 3) = Mat3::Identity() * 0.05;
  EXPECT_LT((F - expected).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(TransitionJacobian, LinearisesTheStepThroughABounce) {
  const physics::Propagator prop{physics::Environment{}};
  physics::BallState s = serve();
  s.p_m = Vec3(0.3, 0.1, 0.06);
  s.v_mps = Vec3(5.0, 0.2, -2.0);
  const double t1 = 0.04;  // the bounce is inside the step
  std::vector<physics::ContactEvent> events;
  (void)prop.propagate(s, 0, t1, &events);
  ASSERT_EQ(events.size(), 1u);
  const Mat9 F = transitionJacobian(prop, s, 0, t1);
  Vec9 dx;
  dx << 1e-4, -2e-4, 1e-4, 1e-3, 2e-3, -1e-3, 0.5, -0.3, 0.2;
  const Vec9 moved = toVector(prop.propagate(toState(toVector(s) + dx), 0, t1).state) -
                     toVector(prop.propagate(s, 0, t1).state);
  // The bounce moves with the state: the linearisation must follow it (first order).
  EXPECT_LT((moved - F * dx).norm(), 0.05 * (F * dx).norm());
  // Without the contact's dependence the vertical velocity would not flip: it does.
  EXPECT_LT(F(5, 5), 0.0);
}

std::vector<Measurement> measure(const physics::Propagator& prop, const physics::BallState& s0,
                                 double dt, int n, double sigma_m, std::mt19937_64& rng,
                                 double sigma_v = 0.0) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Measurement> out;
  physics::BallState s = s0;
  for (int i = 0; i < n; ++i) {
    if (i > 0) s = prop.propagate(s, (i - 1) * dt, i * dt).state;
    Measurement m;
    m.t_s = i * dt;
    m.p_m = s.p_m + sigma_m * Vec3(g(rng), g(rng), g(rng));
    const double floor_m = std::max(sigma_m, 1e-5);  // exact data still gets a covariance
    m.cov_p_m2 = Mat3::Identity() * floor_m * floor_m;
    if (sigma_v > 0) {
      m.v_mps = s.v_mps + sigma_v * Vec3(g(rng), g(rng), g(rng));
      m.cov_v_m2ps2 = Mat3::Identity() * sigma_v * sigma_v;
    }
    out.push_back(m);
  }
  return out;
}

TEST(Initialisation, RecoversTheStateFromExactPositions) {
  const physics::Propagator prop{physics::Environment{}};
  physics::BallState s0 = serve();
  s0.w_radps.setZero();
  std::mt19937_64 rng(1);
  const auto m = measure(prop, s0, 0.0025, 8, 0.0, rng);
  const auto r = fitInitialState(prop, m);
  ASSERT_TRUE(r.ok);
  EXPECT_LT((r.estimate.state.p_m - s0.p_m).norm(), 1e-6);
  EXPECT_LT((r.estimate.state.v_mps - s0.v_mps).norm(), 1e-4);
  EXPECT_LT(r.rms_m, 1e-6);
  EXPECT_THROW((void)fitInitialState(prop, std::vector<Measurement>(m.begin(), m.begin() + 1)),
               Error);
}

TEST(Ekf, TracksANoisyFlightConsistently) {
  const physics::Propagator prop{physics::Environment{}};
  double nees = 0;
  int n = 0;
  double err_p = 0;
  double err_v = 0;
  const int runs = 10;
  for (int run = 0; run < runs; ++run) {
    std::mt19937_64 rng(100 + run);
    const auto m = measure(prop, serve(), 0.0025, 80, 0.002, rng);  // 200 ms at 400 Hz
    BallEkf ekf;
    const std::vector<Measurement> first(m.begin(), m.begin() + 6);
    ASSERT_TRUE(initialiseFilter(ekf, first).ok);
    for (std::size_t i = 6; i < m.size(); ++i)
      EXPECT_NE(ekf.updatePosition(m[i].t_s, m[i].p_m, m[i].cov_p_m2), UpdateResult::BadInput);
    // Truth at the last measurement.
    const auto truth = prop.propagate(serve(), 0, m.back().t_s).state;
    const auto& e = ekf.estimate();
    const Eigen::Matrix<double, 6, 1> d =
        (Eigen::Matrix<double, 6, 1>() << e.state.p_m - truth.p_m, e.state.v_mps - truth.v_mps)
            .finished();
    nees += d.dot(e.cov.topLeftCorner<6, 6>().inverse() * d);
    ++n;
    err_p += (e.state.p_m - truth.p_m).norm();
    err_v += (e.state.v_mps - truth.v_mps).norm();
  }
  // 2 mm position noise at 400 Hz: a few millimetres and a few tenths of a m/s, the level the
  // white-acceleration process noise allows.
  EXPECT_LT(err_p / runs, 0.003);
  EXPECT_LT(err_v / runs, 0.3);
  std::cerr << "mean NEES " << nees / n << ", position error " << err_p / runs * 1e3
            << " mm, velocity error " << err_v / runs << " m/s\n";
  // Consistent within a generous band (6 dof; process noise makes it conservative).
  EXPECT_LT(nees / n, 12.0);
  EXPECT_GT(nees / n, 0.5);
}

TEST(Ekf, GatesOutliersAndRejectsBadInput) {
  const physics::Propagator prop{physics::Environment{}};
  std::mt19937_64 rng(3);
  const auto m = measure(prop, serve(), 0.0025, 10, 0.001, rng);
  BallEkf ekf;
  EXPECT_EQ(ekf.updatePosition(0, Vec3::Zero(), Mat3::Identity()), UpdateResult::NotInitialised);
  ASSERT_TRUE(initialiseFilter(ekf, m).ok);
  const double t = m.back().t_s + 0.0025;
  const auto truth = prop.propagate(serve(), 0, t).state;
  EXPECT_EQ(ekf.updatePosition(t, truth.p_m + Vec3(0.5, 0, 0), Mat3::Identity() * 1e-6),
            UpdateResult::Gated);
  EXPECT_EQ(ekf.updatePosition(t, Vec3(std::nan(""), 0, 0), Mat3::Identity() * 1e-6),
            UpdateResult::BadInput);
  EXPECT_EQ(ekf.updatePosition(t, truth.p_m, -Mat3::Identity()), UpdateResult::BadInput);
  Mat3 lopsided = Mat3::Identity() * 1e-6;  // positive definite in its lower triangle only
  lopsided(0, 1) = 5e-6;
  EXPECT_EQ(ekf.updatePosition(t, truth.p_m, lopsided), UpdateResult::BadInput);
  EXPECT_EQ(ekf.updatePosition(t, truth.p_m, Mat3::Identity() * 1e-6), UpdateResult::Accepted);
  EXPECT_EQ(ekf.updatePosition(t - 0.001, truth.p_m, Mat3::Identity() * 1e-6),
            UpdateResult::BadInput);  // older than the estimate
}

// A window no single flight explains (the second half of it from another flight, as across a
// racket hit) fails the fit, and a measurement that is not finite is an error.
TEST(Initialisation, FailsOnAWindowNoFlightExplains) {
  const physics::Propagator prop{physics::Environment{}};
  std::mt19937_64 rng(4);
  auto m = measure(prop, serve(), 0.0025, 8, 0.001, rng);
  EXPECT_TRUE(fitInitialState(prop, m).ok);
  for (std::size_t i = 4; i < m.size(); ++i) m[i].p_m.x() -= 0.05 * double(i - 3);  // a return
  EXPECT_FALSE(fitInitialState(prop, m).ok);
  m[2].p_m.y() = std::nan("");
  EXPECT_THROW((void)fitInitialState(prop, m), Error);
  BallTracker tracker;
  EXPECT_THROW((void)tracker.accept(m[2]), Error);
}

// A velocity measurement no ball has (a detector's px/ms taken for px/s): the fit starts from
// it, its flight overflows, and the fit fails or ends finite without the solver's libraries
// writing anything (they had printed their errors to stdout and stderr).
TEST(Initialisation, AnImpossibleVelocityFailsQuietly) {
  const physics::Propagator prop{physics::Environment{}};
  std::mt19937_64 rng(5);
  auto m = measure(prop, serve(), 0.0025, 8, 0.001, rng, 0.1);
  m.front().v_mps = Vec3(3e5, 0, 0);
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const InitResult r = fitInitialState(prop, m);
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
  EXPECT_TRUE(!r.ok || (r.estimate.state.p_m.allFinite() && r.estimate.cov.allFinite()));
  EXPECT_FALSE(r.ok);  // no flight from 300 km/s through eight measurements 1 mm apart
}

TEST(Prediction, BounceMatchesThePropagatorAndItsSpread) {
  const physics::Propagator prop{physics::Environment{}};
  BallEstimate e;
  e.state = serve();
  e.cov = Mat9::Zero();
  e.cov.block<3, 3>(0, 0) = Mat3::Identity() * 1e-6;
  e.cov.block<3, 3>(3, 3) = Mat3::Identity() * 0.01;
  e.cov.block<3, 3>(6, 6) = Mat3::Identity() * 100.0;
  const auto b = predictBounce(prop, e, 1.0);
  ASSERT_TRUE(b.found);
  const auto r = prop.untilContact(e.state, 0, 1.0, physics::maskOf(physics::ContactType::Table));
  EXPECT_DOUBLE_EQ(b.t_s, r.t_s);
  EXPECT_NEAR(b.p_m.z(), kBallRadiusM, 1e-6);
  // Monte Carlo spread of the bounce point against the first-order covariance.
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::LLT<Mat9> llt(e.cov);
  double sx = 0, st = 0;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    Vec9 z;
    for (int k = 0; k < 9; ++k) z(k) = g(rng);
    const Vec9 x = toVector(e.state) + Mat9(llt.matrixL()) * z;
    const auto q =
        prop.untilContact(toState(x), 0, 1.0, physics::maskOf(physics::ContactType::Table));
    ASSERT_EQ(q.stop, physics::Stop::Contact);
    sx += std::pow(q.contact.before.p_m.x() - b.p_m.x(), 2);
    st += std::pow(q.t_s - b.t_s, 2);
  }
  EXPECT_NEAR(std::sqrt(sx / n), std::sqrt(b.cov_p_m2(0, 0)), 0.15 * std::sqrt(b.cov_p_m2(0, 0)));
  EXPECT_NEAR(std::sqrt(st / n), std::sqrt(b.var_t_s2), 0.15 * std::sqrt(b.var_t_s2));
  EXPECT_TRUE(b.has_covariance);
}

// A drop onto the table's very edge: the flight moved by the differences' step misses the table,
// so the bounce is found but its uncertainty is marked unknown, not reported as zero.
TEST(Prediction, ABounceOnTheTablesEdgeHasNoCovariance) {
  const physics::Propagator prop{physics::Environment{}};
  BallEstimate e;
  const double edge_x = physics::Environment{}.table.halfLength();
  e.state = physics::BallState{Vec3(edge_x - 2e-7, 0.1, 0.3), Vec3::Zero(), Vec3::Zero()};
  e.cov = Mat9::Identity() * 1e-6;
  const auto b = predictBounce(prop, e, 1.0);
  ASSERT_TRUE(b.found);
  EXPECT_FALSE(b.has_covariance);
  EXPECT_EQ(b.var_t_s2, 0.0);
  e.state.p_m.x() = edge_x - 0.1;  // well inside
  EXPECT_TRUE(predictBounce(prop, e, 1.0).has_covariance);
}

TEST(Prediction, CrossesAHittingPlaneBehindTheTable) {
  const physics::Propagator prop{physics::Environment{}};
  BallEstimate e;
  e.state = serve();
  e.cov = Mat9::Identity() * 1e-6;
  const auto p = predictAtPlane(prop, e, 1.7, 1.5);
  ASSERT_TRUE(p.found);
  EXPECT_NEAR(p.state.p_m.x(), 1.7, 1e-6);
  const auto at = prop.propagate(e.state, 0, p.t_s).state;
  EXPECT_LT((at.p_m - p.state.p_m).norm(), 1e-6);
  EXPECT_FALSE(predictAtPlane(prop, e, -3.0, 1.5).found);  // behind the ball
}

}  // namespace
}  // namespace rallies::track

namespace rallies::track {
namespace {

// Times from whole microseconds: 17500e-6 - 7500e-6 is a hair below 0.01 in doubles, and the
// initialisation still comes with the measurement 10 ms after the first, wherever the clock is.
TEST(Tracker, InitialisesAfterItsIntervalWhateverTheClocksOffset) {
  const physics::Propagator prop{physics::Environment{}};
  const physics::BallState s{Vec3(-1.2, 0.0, 0.3), Vec3(6.0, 0.0, 1.0), Vec3::Zero()};
  for (const std::int64_t t0_us : {0, 7500, 12345000}) {
    BallTracker tracker;
    int initialised_at = -1;
    for (int i = 0; i < 8 && initialised_at < 0; ++i) {
      const std::int64_t t_us = t0_us + 2500 * i;
      Measurement m;
      m.t_s = double(t_us) * 1e-6;
      m.p_m = prop.propagate(s, 0.0, double(t_us - t0_us) * 1e-6).state.p_m;
      m.cov_p_m2 = Mat3::Identity() * 1e-6;
      if (tracker.accept(m) == Accepted::Initialised) initialised_at = i;
    }
    EXPECT_EQ(initialised_at, 4) << t0_us;
  }
}

TEST(Tracker, InitialisesTracksAndStartsANewSegmentAfterAHit) {
  const physics::Propagator prop{physics::Environment{}};
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0.0, 0.002);
  BallTracker tracker;
  // A flight, then a "hit" at t = 0.15 s: the velocity reverses.
  physics::BallState s;
  s.p_m = Vec3(-1.4, 0.1, 0.30);
  s.v_mps = Vec3(7.0, -0.4, 1.5);
  s.w_radps = Vec3(20.0, 120.0, -30.0);
  physics::BallState hit;
  int initialised = 0, updated = 0, new_segments = 0;
  for (int i = 0; i <= 120; ++i) {
    const double t = 0.0025 * i;
    physics::BallState now;
    if (t < 0.15) {
      now = prop.propagate(s, 0, t).state;
    } else {
      if (hit.v_mps.isZero()) {
        hit = prop.propagate(s, 0, 0.15).state;
        hit.v_mps = Vec3(-8.0, 0.5, 2.0);
      }
      now = prop.propagate(hit, 0.15, t).state;
    }
    Measurement m;
    m.t_s = t;
    m.p_m = now.p_m + Vec3(g(rng), g(rng), g(rng));
    m.cov_p_m2 = Mat3::Identity() * 4e-6;
    switch (tracker.accept(m)) {
      case Accepted::Initialised:
        ++initialised;
        break;
      case Accepted::Updated:
        ++updated;
        break;
      case Accepted::NewSegment:
        ++new_segments;
        break;
      default:
        break;
    }
  }
  EXPECT_EQ(new_segments, 1);
  EXPECT_EQ(initialised, 2);
  EXPECT_EQ(tracker.segments(), 2);
  EXPECT_GT(updated, 90);
  ASSERT_TRUE(tracker.estimate().has_value());
  EXPECT_LT(tracker.estimate()->state.v_mps.x(), -5.0);  // the new flight's direction
  Measurement late;
  late.t_s = 0.1;
  EXPECT_THROW(tracker.accept(late), Error);
}

}  // namespace
}  // namespace rallies::track
