// Spin from the dotted ball: the stencil, dot directions, Kabsch, identification by geometric
// hashing, the dot finder on a synthetic Bayer frame, and the per-flight spin regression with its
// aliasing cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/label/frame_detector.hpp"
#include "rallies/label/spin.hpp"
#include "rallies/sim/scene.hpp"

namespace rallies::label {
namespace {

constexpr double kDeg = kPi / 180.0;

double angle(const Mat3& a, const Mat3& b) {
  return rotationLog(a.transpose() * b).norm();
}

Mat3 randomRotation(std::mt19937_64& gen) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(gen), n(gen), n(gen), n(gen));
  q.normalize();
  return q.toRotationMatrix();
}

Vec3 jitter(const Vec3& u, double sigma_rad, std::mt19937_64& gen) {
  std::normal_distribution<double> n(0.0, sigma_rad);
  return (u + Vec3(n(gen), n(gen), n(gen))).normalized();
}

/// The dots of a ball with orientation R that a viewer in direction `view` (from the ball) sees
/// well: within 60 degrees of the line of sight.
std::vector<Vec3> visibleDots(const Mat3& R, const Vec3& view) {
  std::vector<Vec3> out;
  for (const Vec3& d : sim::ballDots()) {
    const Vec3 w = R * d;
    if (w.dot(view.normalized()) > std::cos(60 * kDeg)) out.push_back(w);
  }
  return out;
}

TEST(BallStencil, TwentyDotsWellApart) {
  const auto& dots = sim::ballDots();
  ASSERT_EQ(int(dots.size()), sim::kBallDotCount);
  double closest = kPi;
  for (std::size_t i = 0; i < dots.size(); ++i) {
    EXPECT_NEAR(dots[i].norm(), 1.0, 1e-12);
    for (std::size_t j = i + 1; j < dots.size(); ++j)
      closest = std::min(closest, std::acos(std::clamp(dots[i].dot(dots[j]), -1.0, 1.0)));
  }
  EXPECT_GE(closest, sim::kBallDotMinSeparationRad);
  EXPECT_GT(closest, 2 * sim::kBallDotRadiusRad);  // dots never touch
}

TEST(Kabsch, RecoversAKnownRotationFromNoisyPairs) {
  std::mt19937_64 gen(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Mat3 R = randomRotation(gen);
    std::vector<Vec3> body, world;
    for (const Vec3& d : sim::ballDots()) {
      body.push_back(d);
      world.push_back(jitter(R * d, 0.5 * kDeg, gen));
    }
    const Mat3 est = kabsch(body, world);
    EXPECT_NEAR(est.determinant(), 1.0, 1e-9);
    EXPECT_LT(angle(est, R), 1.0 * kDeg) << trial;
  }
  // Exact pairs: exact rotation.
  const Mat3 R = randomRotation(gen);
  std::vector<Vec3> body{Vec3::UnitX(), Vec3::UnitY()}, world{R * Vec3::UnitX(), R * Vec3::UnitY()};
  EXPECT_LT(angle(kabsch(body, world), R), 1e-9);
  EXPECT_THROW((void)kabsch(std::vector<Vec3>{Vec3::UnitX()}, std::vector<Vec3>{Vec3::UnitX()}),
               Error);
}

TEST(DotPatternMatcher, IdentifiesTheOrientationFromOneView) {
  const DotPatternMatcher matcher(sim::ballDots());
  std::mt19937_64 gen(11);
  int ok = 0, wrong = 0, trials = 300;
  for (int trial = 0; trial < trials; ++trial) {
    const Mat3 R = randomRotation(gen);
    const Vec3 view = randomRotation(gen).col(0);
    auto obs = visibleDots(R, view);
    for (auto& u : obs) u = jitter(u, 1.0 * kDeg, gen);
    const auto est = matcher.match(obs);
    if (!est.ok) continue;
    ++ok;
    // A wrong identification is tens of degrees off; 4 noisy dots may give a few degrees.
    if (angle(est.world_from_ball, R) > 10 * kDeg) ++wrong;
  }
  // A cone of 60 degrees holds about 5 of the 20 dots; some views hold too few.
  EXPECT_GT(ok, trials * 85 / 100);
  EXPECT_EQ(wrong, 0);
}

TEST(DotPatternMatcher, IgnoresASpuriousDotAndRejectsTooFew) {
  const DotPatternMatcher matcher(sim::ballDots());
  std::mt19937_64 gen(5);
  int tested = 0;
  for (int trial = 0; trial < 100 && tested < 20; ++trial) {
    const Mat3 R = randomRotation(gen);
    const Vec3 view = randomRotation(gen).col(2);
    auto obs = visibleDots(R, view);
    if (obs.size() < 6) continue;
    ++tested;
    // A dark speck in view that is no dot (at least 15 degrees from every dot).
    Vec3 speck;
    do {
      speck = jitter(view, 0.5, gen);
    } while (speck.dot(view) < 0.6 ||
             std::any_of(sim::ballDots().begin(), sim::ballDots().end(),
                         [&](const Vec3& d) { return (R * d).dot(speck) > std::cos(15 * kDeg); }));
    obs.push_back(speck);
    const auto est = matcher.match(obs);
    ASSERT_TRUE(est.ok);
    EXPECT_EQ(est.inliers, int(obs.size()) - 1);
    EXPECT_LT(angle(est.world_from_ball, R), 1e-6);
  }
  EXPECT_EQ(tested, 20);
  // Three dots are below the minimum of four.
  const auto few = visibleDots(Mat3::Identity(), Vec3::UnitZ());
  ASSERT_GE(few.size(), 3u);
  EXPECT_FALSE(matcher.match(std::vector<Vec3>(few.begin(), few.begin() + 3)).ok);
  EXPECT_THROW(DotPatternMatcher(std::vector<Vec3>{Vec3::UnitX(), Vec3::UnitY()}), Error);
}

CameraModel camera() {
  CameraModel c;
  c.name = "spin";
  c.kind = CameraKind::Frame;
  c.width_px = 640;
  c.height_px = 480;
  c.fx_px = c.fy_px = 2400;
  c.cx_px = 320;
  c.cy_px = 240;
  c.world_from_camera = lookAt(Vec3(0, -2.0, 0.6), Vec3(0.02, 0, 0.3));
  return c;
}

TEST(DotDirections, BackProjectsPointsOnTheBall) {
  const CameraModel cam = camera();
  const Vec3 c(0.0, 0.0, 0.3);
  std::mt19937_64 gen(2);
  const Vec3 to_cam = (cam.world_from_camera.t - c).normalized();
  std::vector<Vec2> px;
  std::vector<Vec3> truth;
  for (int k = 0; k < 50; ++k) {
    Vec3 u = randomRotation(gen).col(0);
    if (u.dot(to_cam) < 0.3) continue;
    const auto pr = projectWithJacobian(cam, c + kBallRadiusM * u);
    ASSERT_TRUE(pr);
    px.push_back(pr->uv_px);
    truth.push_back(u);
  }
  ASSERT_GT(px.size(), 10u);
  const Vec2 centre = projectWithJacobian(cam, c)->uv_px;
  // A fitted centre 3 mm off along the line of sight changes little; the image centre fixes the
  // rest.
  const Vec3 c_fit = c + 0.003 * to_cam;
  const auto dirs = dotDirections(cam, px, centre, c_fit);
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    EXPECT_NEAR(dirs[i].norm(), 1.0, 1e-12);
    EXPECT_LT(std::acos(std::clamp(dirs[i].dot(truth[i]), -1.0, 1.0)), 3 * kDeg) << i;
  }
  const auto exact = dotDirections(cam, px, centre, c);
  for (std::size_t i = 0; i < exact.size(); ++i)
    EXPECT_LT(std::acos(std::clamp(exact[i].dot(truth[i]), -1.0, 1.0)), 1e-6);
}

/// A Bayer frame (RGGB, 12 bits) of an orange ball of radius r_px at `centre` with dark discs at
/// `dots`, over a grey background; 4 x 4 supersampled.
std::vector<std::uint16_t> syntheticFrame(const CameraModel& cam, const Vec2& centre, double r_px,
                                          const std::vector<Vec2>& dots, double dot_r_px) {
  std::vector<std::uint16_t> f(std::size_t(cam.width_px * cam.height_px));
  const Vec3 orange(0.85, 0.35, 0.05), grey(0.3, 0.3, 0.3), black(0.03, 0.03, 0.03);
  for (int y = 0; y < cam.height_px; ++y)
    for (int x = 0; x < cam.width_px; ++x) {
      Vec3 acc = Vec3::Zero();
      for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) {
          const Vec2 p(x + (sx + 0.5) / 4, y + (sy + 0.5) / 4);
          Vec3 c = grey;
          if ((p - centre).norm() < r_px) {
            c = orange;
            for (const auto& d : dots)
              if ((p - d).norm() < dot_r_px) c = black;
          }
          acc += c / 16.0;
        }
      const int ch = (y & 1) == 0 ? ((x & 1) == 0 ? 0 : 1) : ((x & 1) == 0 ? 1 : 2);
      f[std::size_t(y * cam.width_px + x)] = std::uint16_t(64 + acc[ch] * (4095 - 64));
    }
  return f;
}

TEST(FindDots, FindsTheDotsOfASyntheticBall) {
  const CameraModel cam = camera();
  const Vec2 centre(301.3, 250.7);
  const double r = 24.0;
  const std::vector<Vec2> dots{{295.2, 243.1}, {310.4, 252.0}, {300.0, 262.5}, {288.0, 255.0}};
  const auto frame = syntheticFrame(cam, centre, r, dots, 3.4);
  BayerFormat bf;
  bf.width_px = cam.width_px;
  bf.height_px = cam.height_px;
  bf.black_level_dn = 64;
  FrameBallDetector det(cam, bf, FrameDetectorConfig{});
  BallCandidate ball;
  ball.centre_px = centre;
  ball.radius_px = r;
  const auto found = det.findDots(frame, ball, DotDetectorConfig{});
  ASSERT_EQ(found.size(), dots.size());
  for (const auto& d : dots) {
    double best = 1e9;
    for (const auto& f : found) best = std::min(best, (f - d).norm());
    EXPECT_LT(best, 0.4) << d.transpose();
  }
  // A small ball is not searched.
  ball.radius_px = 8;
  EXPECT_TRUE(det.findDots(frame, ball, DotDetectorConfig{}).empty());
  // A ball at the border is not searched.
  ball.radius_px = r;
  ball.centre_px = Vec2(10, 10);
  EXPECT_TRUE(det.findDots(frame, ball, DotDetectorConfig{}).empty());
}

/// Orientations of a ball spinning at w from R0, at the given times (us).
std::vector<TimedOrientation> spinning(const Vec3& w, const std::vector<TimeUs>& t_us,
                                       double noise_rad, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  const Mat3 R0 = randomRotation(gen);
  std::normal_distribution<double> n(0.0, noise_rad);
  std::vector<TimedOrientation> out;
  for (TimeUs t : t_us) {
    const Vec3 e(n(gen), n(gen), n(gen));
    out.push_back({t, rotationExp(e) * rotationExp(w * double(t - t_us.front()) * 1e-6) * R0});
  }
  return out;
}

std::vector<TimeUs> every5ms(int n) {
  std::vector<TimeUs> t;
  for (int k = 0; k < n; ++k) t.push_back(1'000'000 + 5000 * k);
  return t;
}

/// Kinematics of a flight at v with spin w (the measured acceleration the physics gives).
FlightKinematics kinematics(const Vec3& v, const Vec3& w, const physics::FlightParams& f) {
  FlightKinematics k;
  for (int i = 0; i < 5; ++i) {
    physics::BallState s;
    s.v_mps = v;
    s.w_radps = w;
    k.v_mps.push_back(v);
    k.a_mps2.push_back(physics::acceleration(f, s));
  }
  return k;
}

double rps(double r) {
  return 2 * kPi * r;
}

TEST(RegressSpin, RecoversSpinsBelowTheAliasingLimit) {
  const physics::FlightParams flight;
  const SpinConfig cfg;
  for (const double f : {10.0, 45.0, 85.0}) {
    const Vec3 w = Vec3(0.3, 1.0, -0.2).normalized() * rps(f);
    const auto o = spinning(w, every5ms(16), 1.5 * kDeg, 7);
    const auto kin = kinematics(Vec3(8, 0.5, 1), w, flight);
    const auto est = regressSpin(o, cfg, flight, &kin);
    ASSERT_EQ(est.status, SpinStatus::Ok) << f;
    EXPECT_LT((est.w_radps - w).norm(), 0.02 * w.norm()) << f;
    EXPECT_EQ(est.used, 16);
  }
}

TEST(RegressSpin, ResolvesAliasesAboveHalfATurnPerFrameWithTheMagnusForce) {
  const physics::FlightParams flight;
  const SpinConfig cfg;
  // 130 rps topspin-like about y: between frames the ball turns 0.65 turns, which looks like
  // 70 rps the other way.
  const Vec3 w = Vec3(0.1, 1.0, 0.05).normalized() * rps(130);
  const auto o = spinning(w, every5ms(14), 1.0 * kDeg, 9);
  const auto kin = kinematics(Vec3(9, 0.3, 0.5), w, flight);
  const auto est = regressSpin(o, cfg, flight, &kin);
  EXPECT_GE(est.candidates, 2);
  ASSERT_EQ(est.status, SpinStatus::Ok);
  EXPECT_LT((est.w_radps - w).norm(), 0.02 * w.norm());
  // Without a trajectory the aliases cannot be told apart: flagged, not guessed.
  const auto blind = regressSpin(o, cfg, flight, nullptr);
  EXPECT_EQ(blind.status, SpinStatus::Ambiguous);
  // A flight whose fitted acceleration fits no candidate (a short flight's noisy cubic): flagged.
  // The error is along the flight, where no Magnus force (always across the velocity) can reach.
  auto noisy = kin;
  for (std::size_t i = 0; i < noisy.a_mps2.size(); ++i)
    noisy.a_mps2[i] += 40.0 * noisy.v_mps[i].normalized();
  EXPECT_EQ(regressSpin(o, cfg, flight, &noisy).status, SpinStatus::Ambiguous);
  // A spin along the flight has no Magnus force: flagged too.
  const Vec3 w_along = Vec3(1, 0, 0) * rps(130);
  const auto o2 = spinning(w_along, every5ms(14), 1.0 * kDeg, 10);
  const auto kin2 = kinematics(Vec3(9, 0, 0), w_along, flight);
  EXPECT_EQ(regressSpin(o2, cfg, flight, &kin2).status, SpinStatus::Ambiguous);
}

TEST(RegressSpin, UnevenStepsSeparateAliasesWithoutATrajectory) {
  const physics::FlightParams flight;
  const SpinConfig cfg;
  const Vec3 w = Vec3(0, 0.2, 1.0).normalized() * rps(120);
  // Frames 0..13 with frames 4, 5 and 9 dropped, so steps of 5, 15 and 10 ms occur.
  std::vector<TimeUs> t;
  for (int k = 0; k < 14; ++k)
    if (k != 4 && k != 5 && k != 9) t.push_back(5000 * k);
  // And one orientation 1 ms off the 200 Hz grid (a camera with another exposure).
  t.push_back(5000 * 4 + 1000);
  std::sort(t.begin(), t.end());
  const auto o = spinning(w, t, 1.0 * kDeg, 12);
  const auto est = regressSpin(o, cfg, flight, nullptr);
  ASSERT_EQ(est.status, SpinStatus::Ok);
  EXPECT_LT((est.w_radps - w).norm(), 0.02 * w.norm());
}

TEST(RegressSpin, DropsMisidentifiedOrientationsAndNeedsEnough) {
  const physics::FlightParams flight;
  const SpinConfig cfg;
  const Vec3 w = Vec3(0.5, 1.0, 0).normalized() * rps(60);
  auto o = spinning(w, every5ms(15), 1.0 * kDeg, 4);
  std::mt19937_64 gen(1);
  o[3].world_from_ball = randomRotation(gen);
  o[8].world_from_ball = randomRotation(gen);
  const auto kin = kinematics(Vec3(7, 0, 1), w, flight);
  const auto est = regressSpin(o, cfg, flight, &kin);
  ASSERT_EQ(est.status, SpinStatus::Ok);
  EXPECT_EQ(est.used, 13);
  EXPECT_LT((est.w_radps - w).norm(), 0.02 * w.norm());
  const auto three = spinning(w, every5ms(3), 1.0 * kDeg, 4);
  EXPECT_EQ(regressSpin(three, cfg, flight, &kin).status, SpinStatus::TooFew);
}

TEST(SpinConfig, RejectsBadValues) {
  SpinConfig c;
  c.min_inliers = 2;
  EXPECT_THROW(validate(c), Error);
  c = SpinConfig{};
  c.dots.dark_ratio = 1.5;
  EXPECT_THROW(validate(c), Error);
  c = SpinConfig{};
  c.max_spin_rps = -1;
  EXPECT_THROW(validate(c), Error);
}

TEST(RotationLog, InvertsExp) {
  std::mt19937_64 gen(8);
  for (int k = 0; k < 50; ++k) {
    const Vec3 axis = randomRotation(gen).col(0);
    const double a = (k + 0.5) / 50.0 * kPi * 0.999;
    const Vec3 phi = axis * a;
    EXPECT_LT((rotationLog(rotationExp(phi)) - phi).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace rallies::label
