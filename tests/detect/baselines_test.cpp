// The prior event-based ball detectors (baselines) on synthetic balls, empty windows and clutter,
// and the protocol's scores on a hand-made example.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/detect/baseline_protocol.hpp"
#include "rallies/detect/baselines.hpp"

namespace rallies::detect {
namespace {

const SensorGeometry kSensor{1280, 720};

struct SynthBall {
  double x0_px, y0_px;  ///< centre at t = 0
  double vx_px_per_ms, vy_px_per_ms;
  double r_px;
  [[nodiscard]] double x(TimeUs t) const { return x0_px + vx_px_per_ms * double(t) / 1000.0; }
  [[nodiscard]] double y(TimeUs t) const { return y0_px + vy_px_per_ms * double(t) / 1000.0; }
};

// Events of a moving ball's edge: a Poisson process of `ball_rate_per_ms`, each event at a random
// angle of the circle at its time (kept with probability 0.3 + 0.7 |cos| of the angle to the
// motion, as an edge along the motion changes little), 0.5 px Gaussian jitter; plus uniform
// noise over the sensor at `noise_rate_per_ms`. Time order. The tests use 250 events/ms for the
// ball (about one event per pixel crossed by the edge of an 8 px ball at 3 px/ms). The ball's
// coordinates are in a recording's convention (PixelConvention::Projected: pixel column c spans
// [c, c + 1)), the one runTrajectory's truth is in by default.
std::vector<Event> synthesise(const SynthBall& ball, TimeUs t_end_us, double ball_rate_per_ms,
                              double noise_rate_per_ms, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Event> out;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> jitter(0.0, 0.5);
  const double heading = std::atan2(ball.vy_px_per_ms, ball.vx_px_per_ms);
  std::exponential_distribution<double> gap(ball_rate_per_ms / 1000.0);
  for (double t = gap(rng); t < double(t_end_us); t += gap(rng)) {
    const double a = 2 * kPi * u(rng);
    const double c = std::cos(a - heading);
    if (u(rng) > 0.3 + 0.7 * std::abs(c)) continue;
    const auto ti = TimeUs(t);
    const auto x = long(std::floor(ball.x(ti) + ball.r_px * std::cos(a) + jitter(rng)));
    const auto y = long(std::floor(ball.y(ti) + ball.r_px * std::sin(a) + jitter(rng)));
    if (!kSensor.contains(int(x), int(y))) continue;
    out.push_back({ti, std::uint16_t(x), std::uint16_t(y), std::int16_t(c > 0 ? 1 : 0)});
  }
  if (noise_rate_per_ms > 0) {
    std::exponential_distribution<double> noise_gap(noise_rate_per_ms / 1000.0);
    std::uniform_int_distribution<int> nx(0, kSensor.width_px - 1), ny(0, kSensor.height_px - 1);
    for (double t = noise_gap(rng); t < double(t_end_us); t += noise_gap(rng))
      out.push_back({TimeUs(t), std::uint16_t(nx(rng)), std::uint16_t(ny(rng)),
                     std::int16_t(u(rng) < 0.5 ? 0 : 1)});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  return out;
}

// Dense random events in a square of side `side_px` centred on (cx, cy).
std::vector<Event> clutter(double cx, double cy, int side_px, TimeUs t_end_us, double rate_per_ms,
                           std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> d(-side_px / 2, side_px / 2);
  std::vector<Event> out;
  const auto n = std::size_t(rate_per_ms * double(t_end_us) / 1000.0);
  for (std::size_t i = 0; i < n; ++i) {
    const TimeUs t = TimeUs(double(i) * double(t_end_us) / double(n));
    const int x = std::clamp(int(cx) + d(rng), 0, kSensor.width_px - 1);
    const int y = std::clamp(int(cy) + d(rng), 0, kSensor.height_px - 1);
    out.push_back({t, std::uint16_t(x), std::uint16_t(y), std::int16_t(i % 2)});
  }
  return out;
}

std::vector<TruthSample> labels(const SynthBall& ball, TimeUs t0_us, TimeUs t1_us) {
  std::vector<TruthSample> out;
  for (TimeUs t = t0_us; t <= t1_us; t += 1000)
    out.push_back({t, ball.x(t), ball.y(t), ball.r_px, true});
  return out;
}

std::string paramName(const testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  std::replace(s.begin(), s.end(), '-', '_');
  return s;
}

class BaselineMethod : public testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<BaselineTracker> make() const { return makeBaseline(GetParam(), kSensor); }
  // The paper's protocol: Alberico et al. start (and are placed) at the truth, the others start
  // from their full-sensor detection.
  ProtocolConfig protocol() const {
    ProtocolConfig c;
    c.hint_from_truth = GetParam() == "alberico";
    return c;
  }
};

void expectTracks(BaselineTracker& tracker, const SynthBall& ball, const ProtocolConfig& config,
                  std::uint64_t seed) {
  const auto events = synthesise(ball, 60000, 250.0, 50.0, seed);
  const auto truth = labels(ball, 10000, 60000);
  const TrajectoryResult res = runTrajectory(tracker, events, truth, config);
  ASSERT_TRUE(res.initialised) << tracker.name();
  const std::vector<std::vector<TruthSample>> truths{truth};
  const ProtocolScores s = scoreBaselines(truths, std::span(&res, 1));
  EXPECT_DOUBLE_EQ(s.detection_rate, 1.0);
  EXPECT_GE(double(s.scored), 0.9 * double(truth.size())) << tracker.name();
  EXPECT_LT(s.error_mean_px, 3.0) << tracker.name();
  EXPECT_GT(s.iou_mean, 0.5) << tracker.name();
  // Radius and velocity of the outputs of the second half (once a velocity has settled).
  int n = 0;
  double r_err = 0, vx_err = 0, vy_err = 0;
  for (std::size_t i = truth.size() / 2; i < truth.size(); ++i) {
    if (!res.outputs[i]) continue;
    ++n;
    r_err += std::abs(res.outputs[i]->r_px - ball.r_px);
    vx_err += std::abs(res.outputs[i]->vx_px_per_ms - ball.vx_px_per_ms);
    vy_err += std::abs(res.outputs[i]->vy_px_per_ms - ball.vy_px_per_ms);
  }
  ASSERT_GT(n, 0);
  EXPECT_LT(r_err / n, 2.5) << tracker.name();
  EXPECT_LT(vx_err / n, 1.5) << tracker.name();
  EXPECT_LT(vy_err / n, 1.5) << tracker.name();
}

TEST_P(BaselineMethod, TracksCleanBall) {
  auto tracker = make();
  EXPECT_STREQ(tracker->name(), GetParam().c_str());
  expectTracks(*tracker, {300, 400, 3.0, -1.5, 8.0}, protocol(), 1);
}

TEST_P(BaselineMethod, TracksOtherBallFromHint) {
  auto tracker = make();
  ProtocolConfig c = protocol();
  c.hint_from_truth = true;
  expectTracks(*tracker, {900, 200, -2.0, 3.0, 6.0}, c, 2);
}

TEST_P(BaselineMethod, TracksLargerFasterBall) {
  auto tracker = make();
  expectTracks(*tracker, {200, 300, 4.0, 2.0, 10.0}, protocol(), 3);
}

// Still balls at five sub-pixel places (x and y = c + 0.1 ... c + 0.9 in the truth's
// convention, so that the methods' quantisation to whole or half pixels averages out): every
// method's answers, once converted by runTrajectory, centre on the truth on average. Without the
// conversion (the truth taken as pixel indices) they lie half a pixel below it.
TEST_P(BaselineMethod, AnswersAreInTheTruthsPixelConvention) {
  for (const PixelConvention pixels : {PixelConvention::Projected, PixelConvention::Index}) {
    int n = 0;
    double dx = 0, dy = 0;
    for (int k = 0; k < 5; ++k) {
      const double f = 0.1 + 0.2 * k;
      const SynthBall ball{400 + f, 250 + f, 0.0, 0.0, 8.0};
      const auto events = synthesise(ball, 30000, 250.0, 0.0, 6 + std::uint64_t(k));
      const auto truth = labels(ball, 10000, 30000);
      auto tracker = make();
      ProtocolConfig c = protocol();
      c.truth_pixels = pixels;
      const TrajectoryResult res = runTrajectory(*tracker, events, truth, c);
      ASSERT_TRUE(res.initialised) << tracker->name() << " " << f;
      for (std::size_t i = 0; i < truth.size(); ++i) {
        if (!res.outputs[i]) continue;
        ++n;
        dx += res.outputs[i]->x_px - truth[i].x_px;
        dy += res.outputs[i]->y_px - truth[i].y_px;
      }
    }
    ASSERT_GT(n, 50) << GetParam();
    const double shift = pixels == PixelConvention::Projected ? 0.0 : -0.5;
    EXPECT_NEAR(dx / n, shift, 0.15) << GetParam() << " " << int(pixels);
    EXPECT_NEAR(dy / n, shift, 0.15) << GetParam() << " " << int(pixels);
  }
}

TEST_P(BaselineMethod, EmptyWindow) {
  auto tracker = make();
  const Detection hint{1000, 640, 360, 8, 0, 0, 1};
  EXPECT_FALSE(tracker->initialise({}, 1000, nullptr));
  EXPECT_FALSE(tracker->initialise({}, 1000, &hint));
  tracker->accept({});
  tracker->placeRoi(640, 360);
  EXPECT_FALSE(tracker->generate(2000).has_value());
  // Events far from the hint only: still nothing there.
  const auto far = synthesise({100, 100, 0, 0, 8}, 5000, 250, 0, 4);
  const Detection hint2{5000, 1100, 600, 8, 0, 0, 1};
  EXPECT_FALSE(tracker->initialise(far, 5000, &hint2));
  EXPECT_FALSE(tracker->generate(6000).has_value());
}

TEST_P(BaselineMethod, ClutterIsNotABall) {
  auto tracker = make();
  const auto events = clutter(640, 360, 160, 20000, 3000.0, 5);  // ~2.3 events/px in 20 ms
  const Detection hint{10000, 640, 360, 8, 0, 0, 1};
  const auto first = std::partition_point(events.begin(), events.end(),
                                          [](const Event& e) { return e.t_us <= 10000; });
  const std::span<const Event> all(events);
  const auto n0 = std::size_t(first - events.begin());
  const bool init = tracker->initialise(all.first(n0), 10000, &hint);
  int outputs = 0;
  std::size_t at = n0;
  for (TimeUs t = 11000; t <= 20000; t += 1000) {
    std::size_t next = at;
    while (next < events.size() && events[next].t_us <= t) ++next;
    tracker->accept(all.subspan(at, next - at));
    at = next;
    tracker->placeRoi(640, 360);
    const auto d = tracker->generate(t);
    if (!d) continue;
    ++outputs;
    EXPECT_TRUE(std::isfinite(d->x_px) && std::isfinite(d->y_px) && std::isfinite(d->r_px));
  }
  if (GetParam() == "median") {
    // The median filter has no notion of a circle: it always reports the events' median.
    EXPECT_TRUE(init);
    EXPECT_GT(outputs, 0);
  } else {
    EXPECT_FALSE(init) << tracker->name();
    EXPECT_LE(outputs, 1) << tracker->name();
  }
  // The full-sensor initialisation on clutter alone.
  const bool init_full = tracker->initialise(all.first(n0), 10000, nullptr);
  if (GetParam() != "median") {
    EXPECT_FALSE(init_full) << tracker->name();
  }
}

INSTANTIATE_TEST_SUITE_P(Baselines, BaselineMethod,
                         testing::Values("median", "particle", "eros-hough", "alberico"),
                         paramName);

TEST(BaselineFactory, NamesAndUnknown) {
  const auto names = baselineNames();
  ASSERT_EQ(names.size(), 4u);
  for (const auto& n : names) EXPECT_STREQ(makeBaseline(n, kSensor)->name(), n.c_str());
  EXPECT_THROW(makeBaseline("tebbe", kSensor), Error);
}

TEST(BaselineMotionHistory, SlopeOfRecentPositions) {
  MotionHistory m(3000);
  EXPECT_EQ(m.velocityPxPerMs()[0], 0.0);
  m.push(0, 100, 100);  // older than the span from the newest: ignored
  for (TimeUs t = 5000; t <= 8000; t += 500)
    m.push(t, 10 + 2.0 * double(t) / 1000.0, 20 - 0.5 * double(t) / 1000.0);
  const auto v = m.velocityPxPerMs();
  EXPECT_NEAR(v[0], 2.0, 1e-9);
  EXPECT_NEAR(v[1], -0.5, 1e-9);
}

TEST(BaselineEros, DecaysNeighbourhood) {
  ErosSurface s(kSensor, 7, 0.3);
  s.update(Event{0, 10, 10, 1});
  EXPECT_EQ(s.at(10, 10), 255);
  s.update(Event{1, 13, 10, 1});  // within 3 px: (10, 10) decays once
  s.update(Event{2, 14, 10, 1});  // 4 px away: no decay of (10, 10)
  const double d = std::pow(0.3, 1.0 / 7.0);
  EXPECT_EQ(s.at(10, 10), std::uint8_t(255.0f * float(d)));
  EXPECT_EQ(s.at(14, 10), 255);
  EXPECT_EQ(s.at(13, 10), std::uint8_t(255.0f * float(d)));
  s.update(Event{3, 0, 0, 0});  // at the corner: clipped neighbourhood
  EXPECT_EQ(s.at(0, 0), 255);
}

TEST(BaselineHough, FindsDigitalCircle) {
  ErosSurface s(kSensor, 7, 0.3);
  const double cx = 500, cy = 300, r = 9;
  TimeUs t = 0;
  for (int i = 0; i < 120; ++i) {
    const double a = 2 * kPi * i / 120.0;
    s.update(Event{t++, std::uint16_t(std::lround(cx + r * std::cos(a))),
                   std::uint16_t(std::lround(cy + r * std::sin(a))), 1});
  }
  HoughCircleDetector h;
  // Consecutive events on the ring decay each other; make the ring active by threshold 1.
  HoughCircleConfig c;
  c.active_threshold = 1;
  HoughCircleDetector h1(c);
  const auto found = h1.detect(s, 0, 0, kSensor.width_px, kSensor.height_px);
  ASSERT_TRUE(found.has_value());
  EXPECT_NEAR(found->x_px, cx, 0.5);
  EXPECT_NEAR(found->y_px, cy, 0.5);
  EXPECT_NEAR(found->r_px, r, 1.0);
  EXPECT_FALSE(h.detect(s, 0, 0, 100, 100).has_value());  // nothing in that box
}

TEST(BaselineParticle, DeterministicGivenSeed) {
  const SynthBall ball{600, 300, 2.5, 1.0, 7.0};
  const auto events = synthesise(ball, 30000, 250.0, 50.0, 6);
  const auto truth = labels(ball, 5000, 30000);
  ProtocolConfig c;
  c.hint_from_truth = true;
  ParticleFilterTracker a(kSensor), b(kSensor);
  const auto ra = runTrajectory(a, events, truth, c);
  const auto rb = runTrajectory(b, events, truth, c);
  ASSERT_TRUE(ra.initialised);
  ASSERT_EQ(ra.outputs.size(), rb.outputs.size());
  for (std::size_t i = 0; i < ra.outputs.size(); ++i) {
    ASSERT_EQ(ra.outputs[i].has_value(), rb.outputs[i].has_value());
    if (ra.outputs[i]) {
      EXPECT_EQ(ra.outputs[i]->x_px, rb.outputs[i]->x_px);
      EXPECT_EQ(ra.outputs[i]->r_px, rb.outputs[i]->r_px);
    }
  }
}

TEST(BaselineParticle, RingLikelihood) {
  // A full ring of events scores about one per bin; the same ring seen by a circle far away
  // scores nothing; events inside the circle lower the score.
  ParticleFilterConfig cfg;
  cfg.max_queue_events = 512;  // the whole ring and the centre events
  ParticleFilterTracker pf(kSensor, cfg);
  std::vector<Event> ring;
  for (int i = 0; i < 256; ++i) {
    const double a = 2 * kPi * (i + 0.5) / 256.0;
    ring.push_back({TimeUs(i), std::uint16_t(std::lround(400 + 10 * std::cos(a))),
                    std::uint16_t(std::lround(300 + 10 * std::sin(a))), 1});
  }
  const Detection hint{255, 400, 300, 10, 0, 0, 1};
  ASSERT_TRUE(pf.initialise(ring, 255, &hint));
  const double full = pf.likelihood(400, 300, 10);
  EXPECT_GT(full, 0.8 * cfg.bins);
  EXPECT_LE(full, double(cfg.bins));
  EXPECT_EQ(pf.likelihood(370, 300, 10), 0.0);
  std::vector<Event> inside = ring;
  for (int i = 0; i < 40; ++i) inside.push_back({TimeUs(256 + i), 400, 300, 1});
  pf.initialise(inside, 295, &hint);  // refills the queue (tracking or not)
  // The newest 40 events lie at the centre: each prefix through them only loses score, and
  // the best prefix must take them all to reach the ring, paying 40 penalties.
  const double penalty = cfg.negbias * cfg.bins / (kPi * 100.0);
  EXPECT_NEAR(pf.likelihood(400, 300, 10), std::max(0.0, full - 40 * penalty), 1e-3);
}

// Closed-form IoU of two discs of radius r with centres d apart.
double equalDiscIoU(double r, double d) {
  const double inter = 2 * r * r * std::acos(d / (2 * r)) - d / 2 * std::sqrt(4 * r * r - d * d);
  return inter / (2 * kPi * r * r - inter);
}

TEST(BaselineProtocol, ScoresHandMadeExample) {
  // Trajectory A, initialised: a label before the first visible one (output ignored), then an
  // output 5 px off, a visible label without output (missed), a hidden label with an output
  // (ignored) and an exact output.
  std::vector<TruthSample> a{{0, 10, 10, 5, false},
                             {1000, 10, 10, 5, true},
                             {2000, 20, 20, 5, true},
                             {3000, 25, 25, 5, false},
                             {4000, 30, 30, 5, true}};
  TrajectoryResult ra{
      true,
      {Detection{0, 500, 500, 5, 0, 0, 1}, Detection{1000, 13, 14, 5, 0, 0, 1}, std::nullopt,
       Detection{3000, 300, 300, 5, 0, 0, 1}, Detection{4000, 30, 30, 5, 0, 0, 1}}};
  // Trajectory B: initialisation failed; its outputs do not count.
  std::vector<TruthSample> b{{0, 50, 50, 5, true}};
  TrajectoryResult rb{false, {Detection{0, 90, 90, 5, 0, 0, 1}}};
  // Trajectory C: concentric output at half the radius (IoU 1/4).
  std::vector<TruthSample> c{{0, 0, 0, 4, true}};
  TrajectoryResult rc{true, {Detection{0, 0, 0, 2, 0, 0, 1}}};

  const std::vector<std::vector<TruthSample>> truth{a, b, c};
  const std::vector<TrajectoryResult> results{ra, rb, rc};
  const ProtocolScores s = scoreBaselines(truth, results);
  EXPECT_EQ(s.trajectories, 3u);
  EXPECT_EQ(s.initialised, 2u);
  EXPECT_DOUBLE_EQ(s.detection_rate, 2.0 / 3.0);
  EXPECT_EQ(s.scored, 3u);
  EXPECT_EQ(s.missed, 1u);
  // Errors 5, 0, 0.
  EXPECT_NEAR(s.error_mean_px, 5.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.error_std_px, std::sqrt(25.0 / 3.0 - 25.0 / 9.0), 1e-12);
  const std::vector<double> ious{equalDiscIoU(5, 5), 1.0, 0.25};
  const double m = (ious[0] + ious[1] + ious[2]) / 3;
  double var = 0;
  for (double v : ious) var += (v - m) * (v - m) / 3;
  EXPECT_NEAR(s.iou_mean, m, 1e-9);
  EXPECT_NEAR(s.iou_std, std::sqrt(var), 1e-9);

  EXPECT_THROW(scoreBaselines(truth, std::span(results).first(2)), Error);
  TrajectoryResult bad{true, {}};
  const std::vector<TrajectoryResult> bads{ra, rb, bad};
  EXPECT_THROW(scoreBaselines(truth, bads), Error);
  const ProtocolScores none = scoreBaselines({}, {});
  EXPECT_EQ(none.detection_rate, 0.0);
}

}  // namespace
}  // namespace rallies::detect

namespace rallies::detect {
namespace {

TEST(BaselineConfigFile, RoundTripsEveryParameter) {
  BaselineConfigs c;
  c.median.roi_half_size_px = 21;
  c.median.window_us = 750;
  c.particle.sigma_px = 1.25;
  c.particle.resample_every_step = false;
  c.particle.seed = 123456789012345ULL;
  c.eros_hough.eros_alpha = 0.45;
  c.eros_hough.hough.min_z = 6.5;
  c.alberico.dbscan_eps = 0.0375;
  c.alberico.sub_windows = 4;
  const BaselineConfigs back = parseBaselineConfigs(toYaml(c), "round trip");
  EXPECT_EQ(toYaml(back), toYaml(c));
  EXPECT_EQ(back.median.roi_half_size_px, 21);
  EXPECT_EQ(back.median.window_us, 750);
  EXPECT_DOUBLE_EQ(back.particle.sigma_px, 1.25);
  EXPECT_FALSE(back.particle.resample_every_step);
  EXPECT_EQ(back.particle.seed, 123456789012345ULL);
  EXPECT_DOUBLE_EQ(back.alberico.dbscan_eps, 0.0375);
  // Doubles are written in their shortest exact form: nothing is lost.
  EXPECT_EQ(back.particle.events_per_update_per_r, c.particle.events_per_update_per_r);
  // The median and particle filters start from the EROS + Hough section's bootstrap.
  EXPECT_DOUBLE_EQ(back.median.bootstrap.hough.min_z, 6.5);
  EXPECT_DOUBLE_EQ(back.particle.bootstrap.eros_alpha, 0.45);
}

TEST(BaselineConfigFile, MissingKeysKeepDefaultsAndBadOnesAreErrors) {
  const BaselineConfigs d;
  const BaselineConfigs c = parseBaselineConfigs("alberico:\n  threshold: 0.2\n", "partial");
  EXPECT_DOUBLE_EQ(c.alberico.threshold, 0.2);
  EXPECT_EQ(c.alberico.batch_us, d.alberico.batch_us);
  EXPECT_EQ(toYaml(parseBaselineConfigs("median: {}\n", "empty")), toYaml(d));
  const auto fails = [](const std::string& yaml, const std::string& needle) {
    try {
      (void)parseBaselineConfigs(yaml, "bad.yaml");
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted: " << yaml;
  };
  fails("kalman:\n  sigma: 1\n", "kalman");                       // unknown method
  fails("median:\n  roi_half_size: 30\n", "roi_half_size");       // typo in a key
  fails("particle:\n  truethresh: 1.5\n", "truethresh");          // out of range
  fails("median:\n  min_events: 2.5\n", "integer");               // not an integer
  fails("alberico:\n  r_min_px: 30\n  r_max_px: 10\n", "r_min");  // inconsistent
  fails("median:\n  min_events: 1000\n  max_events: 256\n", "min_events (1000) must not exceed");
  fails("eros_hough:\n  eros_k: 6\n", "odd");
  fails("eros_hough:\n  eros_alpha: 1\n", "bad.yaml: eros_hough.eros_alpha");  // no decay
  fails("eros_hough:\n  eros_alpha: 0\n", "bad.yaml: eros_hough.eros_alpha");
  fails("eros_hough:\n  hough:\n    min_zz: 3\n", "min_zz");
  EXPECT_THROW(loadBaselineConfigs("/nonexistent/baselines.yaml"), Error);
}

TEST(BaselineConfigFile, WithParameterChangesOneValue) {
  const BaselineConfigs d;
  const BaselineConfigs c = withParameter(d, "eros-hough", "hough.min_z", 8);
  EXPECT_DOUBLE_EQ(c.eros_hough.hough.min_z, 8.0);
  EXPECT_DOUBLE_EQ(c.median.bootstrap.hough.min_z, 8.0);
  EXPECT_DOUBLE_EQ(c.eros_hough.hough.min_support, d.eros_hough.hough.min_support);
  EXPECT_EQ(withParameter(d, "median", "min_events", 24).median.min_events, 24);
  EXPECT_THROW(withParameter(d, "median", "no_such", 1), Error);
  EXPECT_THROW(withParameter(d, "kalman", "sigma", 1), Error);
  EXPECT_THROW(withParameter(d, "particle", "truethresh", 2), Error);  // validated
}

}  // namespace
}  // namespace rallies::detect
