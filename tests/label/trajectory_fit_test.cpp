// Polynomial fits, segmentation at contacts and upsampling, on trajectories with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"
#include "rallies/label/trajectory_fit.hpp"

namespace rallies::label {
namespace {

TEST(PolynomialFit, RecoversAKnownCubicExactly) {
  std::vector<double> t, y;
  for (int i = 0; i < 20; ++i) {
    t.push_back(10.0 + 0.005 * i);
    const double u = t.back() - 10.02;
    y.push_back(0.3 - 1.5 * u + 4.9 * u * u + 2.5 * u * u * u);
  }
  const auto c = fitPolynomial(t, y, 3, 10.02);
  EXPECT_NEAR(c[0], 0.3, 1e-9);
  EXPECT_NEAR(c[1], -1.5, 1e-7);
  EXPECT_NEAR(c[2], 4.9, 1e-5);
  EXPECT_NEAR(c[3], 2.5, 1e-3);
  EXPECT_THROW(fitPolynomial({1.0, 2.0}, {1.0, 2.0}, 3, 0.0), Error);
}

/// A ball thrown over the table that bounces at t = 0.3 s (vz reverses, damped), sampled at
/// 200 Hz with mid-exposure times, with Gaussian noise.
std::vector<TrackPoint> bouncingTrack(double noise_m, std::uint64_t seed,
                                      double t_bounce = 0.3012) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, noise_m);
  const double g = 9.81;
  const Vec3 p0(-1.2, 0.1, 0.0);
  const Vec3 v0(4.0, 0.2, 0.0);
  // Before the bounce: z(t) = z0 + vz0 t - g t^2 / 2 with z(t_bounce) = R.
  const double vz_in = -1.6;
  const double z0 = kBallRadiusM - vz_in * t_bounce - 0.5 * g * t_bounce * t_bounce;
  const double vz0 = vz_in + g * t_bounce;
  std::vector<TrackPoint> out;
  for (int k = 0; k < 120; ++k) {
    const double t = 0.0005 + 0.005 * k;
    Vec3 p;
    if (t < t_bounce) {
      p = Vec3(p0.x() + v0.x() * t, p0.y() + v0.y() * t, z0 + vz0 * t - 0.5 * g * t * t);
    } else {
      const double s = t - t_bounce;
      p = Vec3(p0.x() + v0.x() * t_bounce + 0.8 * v0.x() * s, p0.y() + v0.y() * t,
               kBallRadiusM + 0.9 * (-vz_in) * s - 0.5 * g * s * s);
    }
    TrackPoint tp;
    tp.t_us = TimeUs(std::llround(t * 1e6));
    tp.p_m = p + Vec3(n(rng), n(rng), n(rng));
    tp.views = 4;
    out.push_back(tp);
  }
  return out;
}

TEST(ContactDetection, FindsATableBounceWithinTwoMilliseconds) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto track = bouncingTrack(0.001, seed);
    const auto contacts = detectContacts(track);
    ASSERT_EQ(contacts.size(), 1u) << seed;
    EXPECT_NEAR(double(contacts[0].t_us) * 1e-6, 0.3012, 0.002) << seed;
    EXPECT_EQ(contacts[0].kind, ContactKind::Table) << seed;
    EXPECT_NEAR(contacts[0].p_m.z(), kBallRadiusM, 0.01);
  }
}

TEST(ContactDetection, TreatsASingleWildPointAsAnOutlierNotAContact) {
  auto track = bouncingTrack(0.0005, 9);
  track[30].p_m += Vec3(0.05, -0.03, 0.04);
  std::vector<std::size_t> outliers;
  const auto contacts = detectContacts(track, {}, &outliers);
  ASSERT_EQ(contacts.size(), 1u);
  ASSERT_EQ(outliers.size(), 1u);
  EXPECT_EQ(outliers[0], 30u);
}

TEST(ContactDetection, DropsASecondHitOfTheSameKindWithinThirtyMilliseconds) {
  // A ball hit back at z = 0.25 m at t = 0.3 s; the first points after the hit are biased
  // sideways (the ball partly hidden by the racket), which looks like a second kink.
  std::vector<TrackPoint> track;
  for (int k = 0; k < 120; ++k) {
    const double t = 0.0005 + 0.005 * k;
    Vec3 p;
    if (t < 0.3) {
      p = Vec3(-1.0 + 6.0 * t, 0.1, 0.25 + 0.5 * t - 4.9 * t * t);
    } else {
      const Vec3 c(-1.0 + 1.8, 0.1, 0.25 + 0.15 - 4.9 * 0.09);
      const double s = t - 0.3;
      p = c + Vec3(-7.0 * s, 0.5 * s, 1.5 * s - 4.9 * s * s);
      if (s < 0.022) p.y() += 0.02;
    }
    TrackPoint tp;
    tp.t_us = TimeUs(std::llround(t * 1e6));
    tp.p_m = p;
    tp.views = 4;
    track.push_back(tp);
  }
  ContactDetectConfig no_rule;
  no_rule.min_repeat_us = 0;
  const auto raw = detectContacts(track, no_rule);
  ASSERT_EQ(raw.size(), 2u);
  EXPECT_EQ(raw[0].kind, raw[1].kind);
  const auto contacts = detectContacts(track);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(double(contacts[0].t_us) * 1e-6, 0.3, 0.003);
}

TEST(ContactDetection, MatchesContactsWithinATolerance) {
  std::vector<ContactEstimate> ref{{1000, ContactKind::Table, Vec3::Zero()},
                                   {50000, ContactKind::Racket, Vec3::Zero()}};
  std::vector<ContactEstimate> est{{3000, ContactKind::Table, Vec3::Zero()},
                                   {90000, ContactKind::Racket, Vec3::Zero()}};
  const auto m = matchContacts(ref, est, 5000);
  EXPECT_EQ(m.found, 1);
  EXPECT_EQ(m.false_found, 1);
  EXPECT_NEAR(m.mean_abs_dt_ms, 2.0, 1e-9);
}

TEST(SegmentFit, FitsEachFlightWithSubmillimetreResiduals) {
  const auto track = bouncingTrack(0.0003, 4);
  const std::vector<ContactEstimate> contacts{{301200, ContactKind::Table, Vec3::Zero()}};
  const auto fits = fitSegments(track, contacts);
  ASSERT_EQ(fits.size(), 2u);
  for (const auto& f : fits) {
    EXPECT_EQ(f.degree, 3);
    EXPECT_LT(f.rms_m.maxCoeff(), 0.0005);
  }
  EXPECT_EQ(fits[0].end_us, 301200);
  EXPECT_EQ(fits[1].start_us, 301200);
  // Points within the guard of the contact are left out.
  EXPECT_LT(fits[0].last_point_us, 301200 - 1000 + 1);
  // The fitted velocity before the bounce: vz = -1.6 m/s at the contact.
  EXPECT_NEAR(fits[0].velocity(0.3012).z(), -1.6, 0.05);
  EXPECT_NEAR(fits[1].velocity(0.3012).z(), 1.44, 0.05);
}

TEST(SegmentFit, AGapHidingABounceSplitsTheFlightAndAnUnseenStretchDoesNot) {
  // The points from 250 to 350 ms are missing: the bounce at 301 ms falls into the gap, so
  // there is no contact to split at.
  std::vector<TrackPoint> gappy;
  for (const auto& p : bouncingTrack(0.0003, 5))
    if (p.t_us < 250000 || p.t_us > 350000) gappy.push_back(p);
  FitConfig split;
  split.split_gaps_over_us = 40000;
  const auto whole = fitSegments(gappy, {});  // no splitting: one fit over both flights
  ASSERT_EQ(whole.size(), 1u);
  EXPECT_GT(whole[0].dropped, 5);
  const auto fits = fitSegments(gappy, {}, split);
  ASSERT_EQ(fits.size(), 2u);
  for (const auto& f : fits) {
    EXPECT_EQ(f.dropped, 0);
    EXPECT_LT(f.rms_m.maxCoeff(), 0.0005);
  }
  // Each part's labels reach 10 ms beyond its points, not into the gap's middle.
  EXPECT_LT(fits[0].last_point_us, 250000);
  EXPECT_EQ(fits[0].end_us, fits[0].last_point_us + 10000);
  EXPECT_GT(fits[1].first_point_us, 350000);
  EXPECT_EQ(fits[1].start_us, fits[1].first_point_us - 10000);
  // The same gap inside one flight (before the bounce, which is a given contact here): one
  // fit explains both sides, so the flight stays whole and its labels fill the gap.
  std::vector<TrackPoint> unseen;
  for (const auto& p : bouncingTrack(0.0003, 5))
    if (p.t_us < 100000 || p.t_us > 200000) unseen.push_back(p);
  const std::vector<ContactEstimate> bounce{{301200, ContactKind::Table, Vec3::Zero()}};
  const auto kept = fitSegments(unseen, bounce, split);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_LT(kept[0].first_point_us, 100000);
  EXPECT_EQ(kept[0].end_us, 301200);
  // A hit hidden in a 100 ms gap between two short stretches (8 points each): a cubic passes
  // through both, dropping none, but their velocities do not meet (+7 then -9 m/s).
  std::vector<TrackPoint> hit;
  const auto at = [](double t, double y, double z) {
    TrackPoint p;
    p.t_us = TimeUs(std::llround(t * 1e6));
    p.p_m = Vec3(0.1, y, z);
    p.views = 4;
    return p;
  };
  for (int k = 0; k < 8; ++k) {
    const double t = 0.005 * k;
    hit.push_back(at(t, 7.0 * t, 1.0 - 4.905 * t * t));
  }
  const double t_hit = 0.085, y_hit = 7.0 * t_hit, z_hit = 1.0 - 4.905 * t_hit * t_hit;
  for (int k = 0; k < 8; ++k) {
    const double t = 0.135 + 0.005 * k, s = t - t_hit;
    hit.push_back(at(t, y_hit - 9.0 * s, z_hit + 1.0 * s - 4.905 * s * s));
  }
  EXPECT_EQ(fitSegments(hit, {}, split).size(), 2u);
  FitConfig bad;
  bad.split_gaps_over_us = -1;
  EXPECT_THROW((void)fitSegments(gappy, {}, bad), Error);
}

TEST(Upsample, BackwardDifferenceLagsByHalfASample) {
  SegmentFit f;
  f.start_us = 0;
  f.end_us = 100000;
  f.t_ref_s = 0;
  f.degree = 2;
  f.coeffs[2] = {0.1, 2.0, -4.905, 0};  // z = 0.1 + 2 t - g t^2 / 2
  const auto fd = upsample({f}, 0, 100000, 1000, VelocityMethod::BackwardDifference);
  const auto an = upsample({f}, 0, 100000, 1000, VelocityMethod::Analytic);
  ASSERT_EQ(fd.size(), 101u);
  for (std::size_t k = 0; k < fd.size(); ++k) {
    const double t = double(fd[k].t_us) * 1e-6;
    EXPECT_NEAR(an[k].v_mps.z(), 2.0 - 9.81 * t, 1e-9);
    // For a parabola the difference is exactly the velocity half a sample earlier.
    EXPECT_NEAR(fd[k].v_mps.z(), 2.0 - 9.81 * (t - 0.0005), 1e-9);
  }
  // Outside the segment: no sample.
  const auto wide = upsample({f}, -5000, 105000, 1000, VelocityMethod::Analytic);
  EXPECT_EQ(wide.front().segment, -1);
  EXPECT_EQ(wide.back().segment, -1);
}

}  // namespace
}  // namespace rallies::label
