// The calibration recovers known constants from flights simulated with them.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "rallies/core/error.hpp"
#include "rallies/physics/calibration.hpp"
#include "rallies/physics/propagator.hpp"

namespace rallies::physics {
namespace {

/// Flights launched towards -x over the table (like the SpinDOE set), sampled every 7 ms with
/// Gaussian noise, stored in the data frame of `truth` (z offset and tilt removed).
std::vector<io::MeasuredFlight> simulate(const GlobalConstants& truth, int n, double noise_m,
                                         std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_m);
  Environment env = withConstants(Environment{}, truth);
  PropagatorOptions opt;
  opt.contacts = maskOf(ContactType::Table);
  const Propagator prop(env, opt);
  std::vector<io::MeasuredFlight> out;
  for (int i = 0; i < n; ++i) {
    io::MeasuredFlight f;
    f.id = std::to_string(i);
    // Spin in the world frame (as given), a mix of top/back/side spin up to ~60 rps.
    f.spin_radps = Vec3(40 * u(rng), 300 * u(rng), 150 * u(rng));
    f.has_spin = true;
    BallState s{Vec3(1.0 + 0.1 * u(rng), 0.2 * u(rng), 0.3 + 0.1 * u(rng)),
                Vec3(-7.5 + 1.5 * u(rng), 0.3 * u(rng), -0.5 + 0.8 * u(rng)),
                truth.spinInWorld(SpinConvention::AsGiven, f.spin_radps)};
    double t = 0;
    for (int k = 0; k < 60; ++k) {
      const double tk = 0.007 * k;
      s = prop.propagate(s, t, tk).state;
      t = tk;
      const Vec3 data = truth.toData(s.p_m) + Vec3(noise(rng), noise(rng), noise(rng));
      f.t_s.push_back(tk / truth.time_scale);
      f.p_m.push_back(data);
    }
    out.push_back(std::move(f));
  }
  return out;
}

/// Options for flights made by simulate() in the world frame itself: the spin as given, no clock
/// rate, tilt or spin factor to fit.
CalibrationOptions asGivenOptions() {
  CalibrationOptions opt;
  opt.conventions = {SpinConvention::AsGiven};
  opt.fit_time_scale = false;
  opt.fit_tilt = false;
  opt.fit_spin_scale = false;
  return opt;
}

TEST(Calibration, RecoversKnownConstantsFromSimulatedFlights) {
  GlobalConstants truth;
  truth.k_drag_per_m = 0.155;
  truth.k_magnus = 0.003;
  truth.restitution = 0.93;
  truth.friction = 0.21;
  truth.z_offset_m = 0.021;
  truth.time_scale = 0.95;
  truth.tilt_x_rad = 0.004;
  truth.tilt_y_rad = -0.003;
  const auto flights = simulate(truth, 16, 0.001, 7);
  CalibrationOptions opt;
  opt.conventions = {SpinConvention::AsGiven};
  opt.fit_spin_scale = false;
  opt.fit_time_scale = true;  // off by default; here the flights are made with a clock error
  const auto res = calibrate(flights, Environment{}, opt);
  const GlobalConstants& g = res.bestResult().constants;
  EXPECT_NEAR(g.k_drag_per_m, truth.k_drag_per_m, 0.01);
  EXPECT_NEAR(g.k_magnus, truth.k_magnus, 0.0006);
  EXPECT_NEAR(g.restitution, truth.restitution, 0.01);
  EXPECT_NEAR(g.friction, truth.friction, 0.02);
  EXPECT_NEAR(g.z_offset_m, truth.z_offset_m, 0.001);
  EXPECT_NEAR(g.time_scale, truth.time_scale, 0.01);
  EXPECT_NEAR(g.tilt_x_rad, truth.tilt_x_rad, 0.002);
  EXPECT_NEAR(g.tilt_y_rad, truth.tilt_y_rad, 0.002);
  // With the right model the errors are at the noise level (1 mm per axis -> 1.7 mm in 3D).
  EXPECT_LT(res.bestResult().evaluation.median_pre_m, 0.0025);
  EXPECT_LT(res.bestResult().evaluation.median_post_m, 0.004);
  // The per-axis split is a rotation of the same error: its squares add up to the total.
  for (const auto& ev : res.bestResult().evaluation.flights) {
    if (!ev.has_bounce || ev.post_samples == 0) continue;
    EXPECT_NEAR(ev.rms_post_axes_m.norm(), ev.rms_post_m, 1e-9) << ev.id;
  }
  for (int a = 0; a < 3; ++a) EXPECT_LT(res.bestResult().evaluation.median_post_axes_m[a], 0.003);
  // Leaving out a part of the error never makes it larger.
  EXPECT_LE(res.bestResult().evaluation.median_post_without_y_m,
            res.bestResult().evaluation.median_post_m);
  EXPECT_GE(res.bestResult().evaluation.median_post_without_y_m,
            res.bestResult().evaluation.median_post_axes_m.x());
  // The textbook constants are measurably worse on the same flights.
  EXPECT_GT(res.textbook.median_post_m, 2.0 * res.bestResult().evaluation.median_post_m);
}

TEST(Calibration, WrongSpinSignFitsWorse) {
  GlobalConstants truth;
  truth.k_magnus = 0.004;
  const auto flights = simulate(truth, 12, 0.001, 11);
  CalibrationOptions opt = asGivenOptions();
  opt.conventions = {SpinConvention::AsGiven, SpinConvention::Negated};
  const auto res = calibrate(flights, Environment{}, opt);
  EXPECT_EQ(res.bestResult().convention, SpinConvention::AsGiven);
  EXPECT_LT(res.candidates[0].evaluation.median_post_m,
            0.5 * res.candidates[1].evaluation.median_post_m);
}

TEST(Calibration, RecoversAYawOfTheSpinsFrame) {
  // The spin measured in a frame turned by 0.15 rad about the vertical: part of the topspin is
  // about the direction of flight in truth, which only the bounce shows.
  GlobalConstants truth;
  truth.spin_rotation = Vec3(0, 0, 0.15);
  const auto flights = simulate(truth, 12, 0.001, 13);
  CalibrationOptions opt = asGivenOptions();
  const auto without = calibrate(flights, Environment{}, opt);
  opt.fit_spin_yaw = true;
  const auto with = calibrate(flights, Environment{}, opt);
  const GlobalConstants& g = with.bestResult().constants;
  EXPECT_NEAR(g.spin_rotation.z(), 0.15, 0.02);
  EXPECT_EQ(g.spin_rotation.x(), 0.0);  // the yaw alone
  EXPECT_EQ(g.spin_rotation.y(), 0.0);
  EXPECT_EQ(without.bestResult().constants.spin_rotation.norm(), 0.0);
  // Without the yaw the sideways shift after the bounce (the signed mean error) follows the
  // topspin across the flights; a mean never exceeds its RMS.
  double swy = 0, sww = 0, syy = 0, mw = 0, my = 0;
  std::vector<std::pair<double, double>> wy_ey;
  for (const auto& ev : without.bestResult().evaluation.flights) {
    if (!ev.has_bounce || ev.post_samples == 0) continue;
    for (int a = 0; a < 3; ++a)
      EXPECT_LE(std::abs(ev.mean_post_axes_m[a]), ev.rms_post_axes_m[a] + 1e-12) << ev.id;
    wy_ey.emplace_back(ev.initial.w_radps.y(), ev.mean_post_axes_m.y());
  }
  ASSERT_GE(wy_ey.size(), 6u);
  for (const auto& [w, e] : wy_ey) {
    mw += w / double(wy_ey.size());
    my += e / double(wy_ey.size());
  }
  for (const auto& [w, e] : wy_ey) {
    swy += (w - mw) * (e - my);
    sww += (w - mw) * (w - mw);
    syy += (e - my) * (e - my);
  }
  EXPECT_GT(std::abs(swy) / std::sqrt(sww * syy), 0.5);
  // At these forward speeds the bounce slides: the yaw turns the slip a few degrees and moves
  // the ball by a few mm, which the fit with the yaw removes.
  EXPECT_LT(with.bestResult().evaluation.median_post_m,
            0.85 * without.bestResult().evaluation.median_post_m);
}

/// The flights of simulate() with their stored spins replaced by the truth plus Gaussian noise.
std::vector<io::MeasuredFlight> withNoisySpins(std::vector<io::MeasuredFlight> flights,
                                               double sigma_radps, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_radps);
  for (auto& f : flights) f.spin_radps += Vec3(noise(rng), noise(rng), noise(rng));
  return flights;
}

TEST(Calibration, FittingEachFlightsSpinCopesWithWrongMeasuredSpins) {
  // Measured spins 1.6 times too large and off by 30 rad/s per axis. Held fixed in the fit they
  // pull k_m down (the same curves from larger spins) and the contact constants with it; as priors
  // of fitted spins they leave the constants where the flights and bounces put them. The
  // evaluation estimates each spin from its flight's curve (a wide prior), so it needs k_m right.
  GlobalConstants truth;
  truth.k_magnus = 0.003;
  truth.restitution = 0.93;
  truth.friction = 0.21;
  auto flights = simulate(truth, 16, 0.001, 17);
  for (auto& f : flights) f.spin_radps *= 1.6;
  flights = withNoisySpins(std::move(flights), 30.0, 5);
  CalibrationOptions opt = asGivenOptions();
  opt.spin_prior_radps = 1000.0;
  opt.along_spin_prior_radps = 10.0;
  const auto fixed = calibrate(flights, Environment{}, opt);
  opt.fit_flight_spins = true;
  opt.fit_spin_prior_radps = 100.0;
  const auto fitted = calibrate(flights, Environment{}, opt);
  const GlobalConstants& gf = fixed.bestResult().constants;
  const GlobalConstants& gs = fitted.bestResult().constants;

  EXPECT_NEAR(gs.k_magnus, truth.k_magnus, 0.0006);
  EXPECT_NEAR(gs.friction, truth.friction, 0.02);
  EXPECT_NEAR(gs.restitution, truth.restitution, 0.01);
  EXPECT_LT(gf.k_magnus, 0.8 * truth.k_magnus);
  EXPECT_LT(fitted.bestResult().evaluation.median_post_m,
            0.7 * fixed.bestResult().evaluation.median_post_m);
  EXPECT_LT(fitted.bestResult().evaluation.median_pre_m, 0.0025);
  EXPECT_EQ(gs.spin_scale, 1.0);  // a factor on the measured spin means nothing here
  // A rotation of the measured spins' frame is not defined when the spins are fitted.
  opt.fit_spin_yaw = true;
  EXPECT_THROW((void)calibrate(flights, Environment{}, opt), Error);
}

TEST(Calibration, TheAlongFlightPriorHoldsTheSpinNoFlightShows) {
  // The spin about the direction of flight bends no flight before its bounce (w x v = 0): with a
  // tight prior on that component alone the evaluation keeps it at the measured value and
  // estimates the others from the curve.
  GlobalConstants truth;
  truth.k_magnus = 0.003;
  const auto flights = withNoisySpins(simulate(truth, 8, 0.001, 19), 80.0, 9);
  CalibrationOptions opt;
  opt.spin_prior_radps = 1000.0;
  opt.along_spin_prior_radps = 0.01;
  const auto e = evaluateConstants(flights, Environment{}, truth, SpinConvention::AsGiven, opt);
  ASSERT_EQ(e.flights.size(), flights.size());
  double moved = 0;
  for (std::size_t i = 0; i < flights.size(); ++i) {
    const Vec3 v = e.flights[i].initial.v_mps;
    const Vec3 along = Vec3(v.x(), v.y(), 0).normalized();
    const Vec3 d = e.flights[i].initial.w_radps - flights[i].spin_radps;
    // The prior's direction is that of the first samples' velocity, a little off the fitted one.
    const double across = (d - d.dot(along) * along).norm();
    EXPECT_LT(std::abs(d.dot(along)), 1.0 + 0.05 * across) << flights[i].id;
    moved += across / double(flights.size());
  }
  EXPECT_GT(moved, 20.0);  // the components across the flight moved towards the truth
  EXPECT_LT(e.median_pre_m, 0.0025);
}

TEST(Calibration, AFarOffMeasuredSpinDoesNotLeaveTheFitInAFarMinimum) {
  // Real flight 030 of the SpinDOE set is stored with a spin of about 175 rps that its curve does
  // not show; started there, the evaluation's fit stopped in a far minimum (an RMS of 0.2 m with
  // 1000 rad/s of spin). The second start, without spin, fits it to the data's noise.
  const std::filesystem::path dir =
      std::filesystem::path(RALLIES_SHARED_DIR) / "data/real/spindoe-trajectories";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "no real flights at " << dir;
  std::vector<io::MeasuredFlight> one;
  for (auto& f : io::readSpinDoeTrajectories(dir)) {
    if (f.id == "030") one.push_back(std::move(f));
  }
  ASSERT_EQ(one.size(), 1u);
  ASSERT_GT(one[0].spin_radps.norm(), 1000.0);
  const Environment env;
  GlobalConstants g;
  g.k_drag_per_m = env.flight.k_drag_per_m;
  g.k_magnus = env.flight.k_magnus;
  g.restitution = env.table_contact.restitution;
  g.friction = env.table_contact.friction;
  g.z_offset_m = 0.024;
  CalibrationOptions opt;
  opt.spin_prior_radps = 1000.0;
  opt.along_spin_prior_radps = 10.0;
  const auto e = evaluateConstants(one, env, g, SpinConvention::Perpendicular, opt);
  ASSERT_EQ(e.flights.size(), 1u);
  EXPECT_LT(e.flights[0].rms_pre_m, 0.008);
  EXPECT_LT(e.flights[0].initial.w_radps.norm(), 500.0);
}

TEST(Calibration, CrossValidationEvaluatesEachFlightOnceWithConstantsThatNeverSawIt) {
  GlobalConstants truth;
  truth.k_magnus = 0.003;
  truth.friction = 0.21;
  const auto flights = simulate(truth, 10, 0.001, 29);
  CalibrationOptions opt = asGivenOptions();
  const CrossValidation cv = crossValidate(flights, Environment{}, opt, 2);
  ASSERT_EQ(cv.fold_constants.size(), 2u);
  ASSERT_EQ(cv.held_out.flights.size(), flights.size());
  std::vector<std::string> ids;
  for (const auto& f : cv.held_out.flights) ids.push_back(f.id);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(std::adjacent_find(ids.begin(), ids.end()), ids.end());  // each flight once
  // The folds saw different flights: their constants differ, a little.
  EXPECT_NE(cv.fold_constants[0].k_magnus, cv.fold_constants[1].k_magnus);
  for (const auto& g : cv.fold_constants) EXPECT_NEAR(g.friction, truth.friction, 0.02);
  // With the right model the held-out flights are predicted at the noise level too.
  EXPECT_LT(cv.held_out.median_post_m, 0.004);
  EXPECT_THROW((void)crossValidate(flights, Environment{}, opt, 1), Error);
  EXPECT_THROW((void)crossValidate({flights[0]}, Environment{}, opt, 2), Error);
}

TEST(Calibration, FindsTheBounceAndCutsAtAnImpact) {
  GlobalConstants truth;
  auto flights = simulate(truth, 1, 0.0, 3);
  io::MeasuredFlight f = flights[0];
  const BounceSplit split = findBounce(f);
  ASSERT_TRUE(split.has_bounce);
  // The sample at the split is the lowest point near the table, the one before is higher.
  EXPECT_LT(f.p_m[split.first_after].z(), 0.02);
  EXPECT_GT(f.p_m[split.first_after - 1].z(), f.p_m[split.first_after].z());
  EXPECT_EQ(usableEnd(f, split), f.t_s.size());
  // A racket-like reversal of the velocity 10 samples after the bounce ends the usable part.
  const std::size_t hit = split.first_after + 10;
  for (std::size_t j = hit + 1; j < f.p_m.size(); ++j) {
    f.p_m[j] = f.p_m[hit] - (f.p_m[j] - f.p_m[hit]);
  }
  EXPECT_EQ(usableEnd(f, split), hit + 1);
}

TEST(Calibration, ConventionsAndFrames) {
  const Vec3 w(1, 2, 3);
  EXPECT_EQ(applyConvention(SpinConvention::Negated, w), Vec3(-1, -2, -3));
  EXPECT_EQ(applyConvention(SpinConvention::SwappedXY, w), Vec3(2, 1, 3));
  EXPECT_EQ(applyConvention(SpinConvention::Ignored, w), Vec3::Zero());
  const Vec3 perp = applyConvention(SpinConvention::Perpendicular, w, Vec3(2, 0, 0));
  EXPECT_EQ(perp, Vec3(0, 2, 3));
  GlobalConstants g;
  g.tilt_x_rad = 0.01;
  g.tilt_y_rad = -0.02;
  g.z_offset_m = 0.02;
  const Vec3 p(0.3, -0.4, 0.25);
  EXPECT_LT((g.toData(g.toWorld(p)) - p).norm(), 1e-15);
  EXPECT_THROW((void)calibrate({}, Environment{}, CalibrationOptions{}), Error);
}

}  // namespace
}  // namespace rallies::physics
