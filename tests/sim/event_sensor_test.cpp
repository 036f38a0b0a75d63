#include "rallies/sim/event_sensor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"

namespace rallies::sim {
namespace {

/// No mismatch, no low-pass, no noise, no refractory period, L = ln(I).
EventSensorConfig ideal() {
  EventSensorConfig c;
  c.threshold_mismatch = 0.0;
  c.cutoff_hz = 0.0;
  c.shot_noise_rate_hz = 0.0;
  c.leak_rate_hz = 0.0;
  c.hot_pixel_fraction = 0.0;
  c.refractory_us = 0;
  c.log_eps = 1e-12;
  return c;
}

std::vector<Event> drainAll(EventSensor& s) {
  std::vector<Event> out;
  s.drain(std::numeric_limits<TimeUs>::max(), out);
  return out;
}

bool sameEvents(const std::vector<Event>& a, const std::vector<Event>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const Event& l, const Event& r) {
    return l.t_us == r.t_us && l.x == r.x && l.y == r.y && l.p == r.p;
  });
}

bool ordered(const Event& a, const Event& b) {
  if (a.t_us != b.t_us) return a.t_us < b.t_us;
  if (a.y != b.y) return a.y < b.y;
  if (a.x != b.x) return a.x < b.x;
  return a.p <= b.p;
}

std::string errorOf(const std::string& yaml) {
  try {
    parseEventSensorConfig(yaml, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(EventSensor, StepGivesFloorLnKOverCEvents) {
  EventSensorConfig c = ideal();
  c.contrast_on = 0.25;
  c.contrast_off = 0.3;
  for (const double k : {1.2, 1.9, 3.7, 10.0, 55.0}) {
    EventSensor s(3, 2, c, 1);
    const std::vector<float> ones(6, 1.0f);
    s.reset(ones.data(), 0);
    const auto up = static_cast<float>(k);
    const auto down = static_cast<float>(1.0 / k);
    s.update(1, 0, 1, 1, &up, 1000);
    s.update(2, 1, 1, 1, &down, 1000);
    const auto events = drainAll(s);
    int on = 0, off = 0;
    for (const Event& e : events) {
      if (e.p == 1) {
        EXPECT_EQ(e.x, 1);
        EXPECT_EQ(e.y, 0);
        ++on;
      } else {
        EXPECT_EQ(e.x, 2);
        EXPECT_EQ(e.y, 1);
        ++off;
      }
    }
    EXPECT_EQ(on, static_cast<int>(std::floor(std::log(k) / 0.25))) << "k = " << k;
    EXPECT_EQ(off, static_cast<int>(std::floor(std::log(k) / 0.3))) << "k = " << k;
    EXPECT_EQ(s.eventCount().signal_on, static_cast<std::uint64_t>(on));
    EXPECT_EQ(s.eventCount().signal_off, static_cast<std::uint64_t>(off));
  }
}

TEST(EventSensor, LogRampGivesInterpolatedCrossingTimes) {
  EventSensorConfig c = ideal();
  c.contrast_on = 0.2;
  c.contrast_off = 0.15;
  EventSensor s(2, 1, c, 1);
  const std::vector<float> ones(2, 1.0f);
  s.reset(ones.data(), 0);
  // Pixel 0 rises, pixel 1 falls, linearly in log intensity; samples every 1000 us.
  const double period_on_us = 1234.37;  // time per ON crossing
  const double period_off_us = 987.61;  // time per OFF crossing
  const double slope_on = 0.2 / period_on_us, slope_off = 0.15 / period_off_us;
  for (TimeUs t = 1000; t <= 20000; t += 1000) {
    const float v[2] = {static_cast<float>(std::exp(slope_on * static_cast<double>(t))),
                        static_cast<float>(std::exp(-slope_off * static_cast<double>(t)))};
    s.update(0, 0, 2, 1, v, t);
  }
  const auto events = drainAll(s);
  int k_on = 0, k_off = 0;
  for (const Event& e : events) {
    if (e.x == 0) {
      ASSERT_EQ(e.p, 1);
      ++k_on;
      EXPECT_LE(std::abs(static_cast<double>(e.t_us) - k_on * period_on_us), 0.5 + 1e-3)
          << "ON crossing " << k_on << " at " << e.t_us;
    } else {
      ASSERT_EQ(e.p, 0);
      ++k_off;
      EXPECT_LE(std::abs(static_cast<double>(e.t_us) - k_off * period_off_us), 0.5 + 1e-3)
          << "OFF crossing " << k_off << " at " << e.t_us;
    }
  }
  EXPECT_EQ(k_on, static_cast<int>(20000 / period_on_us));
  EXPECT_EQ(k_off, static_cast<int>(20000 / period_off_us));
}

TEST(EventSensor, RefractoryPeriodDropsCloseEvents) {
  EventSensorConfig c = ideal();
  c.contrast_on = c.contrast_off = 0.1;
  for (const TimeUs refractory : {TimeUs{0}, TimeUs{250}, TimeUs{500}}) {
    c.refractory_us = refractory;
    EventSensor s(4, 1, c, 3);
    const std::vector<float> ones(4, 1.0f);
    s.reset(ones.data(), 0);
    // Crossings every 100 us (pixels 0, 1 up, 2, 3 down) for 10 ms, sampled every 50 us.
    for (TimeUs t = 50; t <= 10000; t += 50) {
      const double l = 0.1 * static_cast<double>(t) / 100.0 + 1e-4;
      const auto up = static_cast<float>(std::exp(l)), down = static_cast<float>(std::exp(-l));
      const float v[4] = {up, up, down, down};
      s.update(0, 0, 4, 1, v, t);
    }
    const auto events = drainAll(s);
    std::map<int, TimeUs> last;
    std::map<int, int> per_pixel;
    for (const Event& e : events) {
      if (const auto it = last.find(e.x); it != last.end()) {
        EXPECT_GE(e.t_us - it->second, refractory) << "pixel " << e.x;
      }
      last[e.x] = e.t_us;
      ++per_pixel[e.x];
    }
    const auto& st = s.eventCount();
    EXPECT_EQ(st.signal() + st.dropped_refractory, 4u * 100u);
    if (refractory == 0) {
      EXPECT_EQ(st.dropped_refractory, 0u);
    } else {
      // One crossing every 100 us, one kept per ceil(refractory / 100) crossings.
      const int kept = 100 / static_cast<int>((refractory + 99) / 100);
      for (int x = 0; x < 4; ++x) EXPECT_NEAR(per_pixel[x], kept, 1) << "pixel " << x;
    }
  }
}

TEST(EventSensor, LowPassSpreadsAStepWithTheTimeConstant) {
  EventSensorConfig c = ideal();
  c.contrast_on = c.contrast_off = 0.2;
  c.cutoff_hz = 200.0;
  const double tau_us = 1e6 / (2.0 * kPi * c.cutoff_hz);
  const double dl = 1.1;  // log step: 5 crossings
  const TimeUs t_step = 10000;
  for (const bool up : {true, false}) {
    EventSensor s(1, 1, c, 1);
    const float one = 1.0f;
    const auto after = static_cast<float>(std::exp(up ? dl : -dl));
    s.reset(&one, 0);
    s.update(0, 0, 1, 1, &one, t_step);
    s.update(0, 0, 1, 1, &after, t_step);  // an instantaneous step
    EXPECT_EQ(s.pendingCount(), 0u);
    for (TimeUs t = t_step + 10; t <= t_step + 20000; t += 10) s.update(0, 0, 1, 1, &after, t);
    const auto events = drainAll(s);
    ASSERT_EQ(events.size(), 5u);
    for (std::size_t k = 0; k < events.size(); ++k) {
      EXPECT_EQ(events[k].p, up ? 1 : 0);
      // The filtered level reaches the k-th threshold at t_step - tau ln(1 - k C / dl).
      const double expected = static_cast<double>(t_step) -
                              tau_us * std::log(1.0 - 0.2 * static_cast<double>(k + 1) / dl);
      EXPECT_NEAR(static_cast<double>(events[k].t_us), expected, 1.5) << "event " << k;
    }
    EXPECT_GT(events.front().t_us - t_step, 150);  // the first one lags by 0.2 tau
    // Settled: the filtered level equals the input and further updates cost nothing.
    EXPECT_EQ(s.filteredLevel(0, 0), double(static_cast<float>(std::log(1e-12 + after))));
  }
}

TEST(EventSensor, DimPixelsLagWithIntensityDependentCutoff) {
  EventSensorConfig c = ideal();
  c.contrast_on = 0.2;
  c.cutoff_hz = 400.0;
  c.cutoff_full_intensity = 1.0;
  const auto firstDelay = [&](float base) {
    EventSensor s(1, 1, c, 1);
    const auto after = static_cast<float>(base * std::exp(1.1));
    s.reset(&base, 0);
    s.update(0, 0, 1, 1, &after, 0);
    for (TimeUs t = 10; t <= 50000; t += 10) s.update(0, 0, 1, 1, &after, t);
    const auto events = drainAll(s);
    EXPECT_EQ(events.size(), 5u);
    return events.empty() ? 0.0 : static_cast<double>(events.front().t_us);
  };
  const double bright = firstDelay(0.5f);  // after the step I = 1.5: full cut-off
  const double dim = firstDelay(0.02f);    // after the step I = 0.06: cut-off x 0.06
  EXPECT_NEAR(dim / bright, 1.0 / (0.02 * std::exp(1.1)), 0.05 / (0.02 * std::exp(1.1)));
}

TEST(EventSensor, StaticPixelsProduceNoEvents) {
  EventSensorConfig c = ideal();
  c.threshold_mismatch = 0.03;
  c.cutoff_hz = 400.0;
  c.refractory_us = 100;
  const int w = 64, h = 48;
  EventSensor s(w, h, c, 9);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> img(w * h);
  for (float& v : img) v = u(rng);
  s.reset(img.data(), 0);
  for (TimeUs t = 100; t <= 100000; t += 100) s.update(0, 0, w, h, img.data(), t);
  EXPECT_EQ(s.pendingCount(), 0u);
  EXPECT_EQ(s.eventCount().emitted() + s.eventCount().dropped_refractory, 0u);
  // A change settles: afterwards the same image gives nothing more.
  img[5] = 3.0f * img[5] + 0.5f;
  s.update(0, 0, w, h, img.data(), 100100);
  for (TimeUs t = 100200; t <= 150000; t += 100) s.update(0, 0, w, h, img.data(), t);
  const std::size_t after_change = s.pendingCount();
  EXPECT_GT(after_change, 0u);
  EXPECT_EQ(s.filteredLevel(5, 0), double(static_cast<float>(std::log(1e-12 + img[5]))));
  for (TimeUs t = 150100; t <= 200000; t += 100) s.update(0, 0, w, h, img.data(), t);
  EXPECT_EQ(s.pendingCount(), after_change);
  // Pixels outside the updated region keep their state.
  s.update(0, 0, 8, 8, img.data(), 300000, w);
  EXPECT_EQ(s.lastUpdate(7, 7), 300000);
  EXPECT_EQ(s.lastUpdate(8, 8), 200000);
}

TEST(EventSensor, UpdateChecksItsArguments) {
  EventSensor s(4, 4, ideal(), 1);
  const std::vector<float> img(16, 1.0f);
  EXPECT_THROW(s.update(0, 0, 4, 4, img.data(), 10), std::logic_error);
  s.reset(img.data(), 100);
  EXPECT_THROW(s.update(1, 0, 4, 4, img.data(), 200), std::invalid_argument);
  EXPECT_THROW(s.update(0, 0, 4, 4, img.data(), 50), std::invalid_argument);
  EXPECT_THROW(s.addNoise(100, 50), std::invalid_argument);
  EXPECT_THROW(EventSensor(0, 4, ideal(), 1), std::invalid_argument);
  EventSensorConfig bad = ideal();
  bad.cutoff_hz = -1.0;
  EXPECT_THROW(EventSensor(4, 4, bad, 1), Error);
}

struct NoiseRun {
  std::vector<Event> events;
  EventSensorStats stats;
  std::vector<std::uint32_t> hot;
};

constexpr int kNoiseW = 500, kNoiseH = 400;
constexpr TimeUs kNoiseT1 = 5'000'000;  // 5 s in 1000 calls of 5 ms

NoiseRun runNoise(const EventSensorConfig& c, std::uint64_t seed) {
  EventSensor s(kNoiseW, kNoiseH, c, seed);
  for (TimeUs t = 0; t < kNoiseT1; t += 5000) s.addNoise(t, t + 5000);
  NoiseRun r{drainAll(s), s.eventCount(), s.hotPixels()};
  for (const Event& e : r.events) {
    EXPECT_TRUE(e.t_us >= 0 && e.t_us < kNoiseT1);
    EXPECT_TRUE(e.x < kNoiseW && e.y < kNoiseH);
  }
  return r;
}

TEST(EventSensor, NoiseRates) {
  const double pixel_s = double(kNoiseW) * kNoiseH * 5.0;
  {
    EventSensorConfig c = ideal();
    c.shot_noise_rate_hz = 0.2;
    const auto r = runNoise(c, 5);
    const double expected = 0.2 * pixel_s;
    EXPECT_NEAR(static_cast<double>(r.events.size()), expected, 0.1 * expected);
    EXPECT_EQ(r.stats.noise_shot, r.events.size());
    const auto on =
        std::count_if(r.events.begin(), r.events.end(), [](auto& e) { return e.p == 1; });
    EXPECT_NEAR(static_cast<double>(on) / static_cast<double>(r.events.size()), 0.5, 0.01);
  }
  {
    EventSensorConfig c = ideal();
    c.leak_rate_hz = 0.05;
    const auto r = runNoise(c, 6);
    const double expected = 0.05 * pixel_s;
    EXPECT_NEAR(static_cast<double>(r.events.size()), expected, 0.1 * expected);
    EXPECT_EQ(r.stats.noise_leak, r.events.size());
    for (const Event& e : r.events) ASSERT_EQ(e.p, 1);
  }
  {
    EventSensorConfig c = ideal();
    c.hot_pixel_fraction = 1e-3;
    c.hot_pixel_rate_hz = 100.0;
    const auto r = runNoise(c, 7);
    ASSERT_EQ(r.hot.size(), 200u);
    std::map<std::uint32_t, int> per_pixel;
    for (const std::uint32_t i : r.hot) per_pixel[i] = 0;
    for (const Event& e : r.events) {
      const auto it = per_pixel.find(std::uint32_t(e.y) * kNoiseW + e.x);
      ASSERT_NE(it, per_pixel.end()) << "event on a pixel that is not hot";
      ++it->second;
    }
    ASSERT_EQ(per_pixel.size(), 200u);
    for (const auto& [pixel, n] : per_pixel) EXPECT_NEAR(n, 500, 5 * std::sqrt(500.0)) << pixel;
    EXPECT_NEAR(static_cast<double>(r.events.size()), 200 * 500.0, 0.05 * 200 * 500.0);
    EXPECT_EQ(r.stats.noise_hot, r.events.size());
  }
}

std::vector<Event> scene(std::uint64_t seed) {
  EventSensorConfig c;  // defaults: mismatch, low-pass, noise and hot pixels on
  c.hot_pixel_fraction = 1e-3;
  const int w = 120, h = 80;
  EventSensor s(w, h, c, seed);
  std::vector<float> img(w * h, 0.2f);
  s.reset(img.data(), 0);
  std::vector<Event> out;
  for (int k = 1; k <= 100; ++k) {
    const TimeUs t = 200 * k;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) img[y * w + x] = x < k ? 0.8f : 0.2f;  // a moving edge
    }
    s.update(0, 0, w, h, img.data(), t);
    s.addNoise(t - 200, t);
    s.drain(t - 200, out);
  }
  s.drain(std::numeric_limits<TimeUs>::max(), out);
  return out;
}

TEST(EventSensor, DeterministicBySeed) {
  const auto a = scene(11), b = scene(11), c = scene(12);
  ASSERT_GT(a.size(), 1000u);
  EXPECT_TRUE(sameEvents(a, b));
  EXPECT_FALSE(sameEvents(a, c));
  EventSensorConfig cfg;
  const EventSensor s1(50, 50, cfg, 1), s2(50, 50, cfg, 1), s3(50, 50, cfg, 2);
  int same = 0, differ = 0;
  for (int y = 0; y < 50; ++y) {
    for (int x = 0; x < 50; ++x) {
      same += s1.thresholdOn(x, y) == s2.thresholdOn(x, y);
      differ += s1.thresholdOn(x, y) != s3.thresholdOn(x, y);
    }
  }
  EXPECT_EQ(same, 2500);
  EXPECT_GT(differ, 2400);
}

TEST(EventSensor, DrainIsOrderedAndKeepsEventsAfterTheWatermark) {
  EventSensorConfig c = ideal();
  c.shot_noise_rate_hz = 50.0;
  const int w = 30, h = 20;
  EventSensor s(w, h, c, 2);
  std::vector<float> img(w * h, 1.0f);
  s.reset(img.data(), 0);
  for (int k = 1; k <= 10; ++k) {
    for (int i = 0; i < w * h; ++i) img[i] = ((i * 7 + k) % 5 == 0) ? 4.0f : 1.0f;
    s.update(0, 0, w, h, img.data(), 1000 * k);
  }
  s.addNoise(0, 10000);
  const std::uint64_t total = s.eventCount().emitted();
  ASSERT_GT(total, 1000u);
  std::vector<Event> out{Event{-5, 0, 0, 1}};  // appended to, not replaced
  s.drain(5000, out);
  ASSERT_GT(out.size(), 1u);
  EXPECT_EQ(out.front().t_us, -5);
  for (std::size_t i = 1; i < out.size(); ++i) {
    EXPECT_LT(out[i].t_us, 5000);
    if (i > 1) {
      EXPECT_TRUE(ordered(out[i - 1], out[i])) << i;
    }
  }
  EXPECT_EQ(out.size() - 1 + s.pendingCount(), total);
  const std::size_t first = out.size();
  s.drain(20000, out);
  EXPECT_EQ(s.pendingCount(), 0u);
  EXPECT_EQ(out.size() - 1, total);
  EXPECT_GE(out[first].t_us, 5000);
  for (std::size_t i = first + 1; i < out.size(); ++i) EXPECT_TRUE(ordered(out[i - 1], out[i]));
}

TEST(EventSensorConfig, ParsesAndRejects) {
  const EventSensorConfig d = parseEventSensorConfig("{}", "test.yaml");
  EXPECT_EQ(d.contrast_on, EventSensorConfig{}.contrast_on);
  EXPECT_EQ(d.refractory_us, EventSensorConfig{}.refractory_us);
  const auto root = config::Node::parse(
      "event_sensor:\n  contrast_on: 0.3\n  contrast_off: 0.2\n  refractory_us: 50\n"
      "  cutoff_hz: 0\n  hot_pixel_fraction: 0.001\n",
      "lab.yaml");
  const EventSensorConfig c = parseEventSensorConfig(root["event_sensor"]);
  EXPECT_EQ(c.contrast_on, 0.3);
  EXPECT_EQ(c.contrast_off, 0.2);
  EXPECT_EQ(c.refractory_us, 50);
  EXPECT_EQ(c.cutoff_hz, 0.0);
  EXPECT_EQ(c.hot_pixel_fraction, 0.001);

  const std::string unknown = errorOf("contrast_on: 0.2\ncontrst_off: 0.2\n");
  EXPECT_NE(unknown.find("test.yaml:2"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("unknown key 'contrst_off'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("contrast_off"), std::string::npos) << unknown;  // listed as allowed
  const std::string range = errorOf("leak_rate_hz: 0.1\ncontrast_on: 7\n");
  EXPECT_NE(range.find("test.yaml:2: contrast_on: value 7 out of range [0.001, 5]"),
            std::string::npos)
      << range;
  EXPECT_NE(errorOf("hot_pixel_fraction: -0.1\n").find("hot_pixel_fraction"), std::string::npos);
  EXPECT_NE(errorOf("refractory_us: 2.5\n").find("refractory_us: expected an integer"),
            std::string::npos);
  EXPECT_NE(errorOf("cutoff_hz: fast\n").find("cutoff_hz: expected a number"), std::string::npos);
  EventSensorConfig bad;
  bad.log_eps = 0.0;
  try {
    validate(bad);
    ADD_FAILURE() << "validate accepted log_eps = 0";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("log_eps"), std::string::npos) << e.what();
  }
}

TEST(EventSensorConfig, RandomiseDrawsFromTheRanges) {
  const EventSensorRanges r;
  std::mt19937_64 rng(3), rng2(3);
  EventSensorConfig base;
  base.log_eps = 0.01;
  double min_c = 1, max_c = 0;
  for (int i = 0; i < 500; ++i) {
    const EventSensorConfig c = randomise(base, rng);
    const EventSensorConfig c2 = randomise(base, rng2);
    EXPECT_EQ(c.contrast_on, c2.contrast_on);
    EXPECT_EQ(c.refractory_us, c2.refractory_us);
    EXPECT_NO_THROW(validate(c));
    EXPECT_TRUE(c.contrast_on >= r.contrast_lo && c.contrast_on <= r.contrast_hi);
    const double ratio = c.contrast_off / c.contrast_on;
    EXPECT_TRUE(ratio >= r.contrast_ratio_lo - 1e-12 && ratio <= r.contrast_ratio_hi + 1e-12);
    EXPECT_TRUE(c.threshold_mismatch >= r.mismatch_lo && c.threshold_mismatch <= r.mismatch_hi);
    EXPECT_TRUE(c.cutoff_hz >= r.cutoff_lo_hz && c.cutoff_hz <= r.cutoff_hi_hz);
    EXPECT_TRUE(c.shot_noise_rate_hz >= r.shot_lo_hz && c.shot_noise_rate_hz <= r.shot_hi_hz);
    EXPECT_TRUE(c.leak_rate_hz >= r.leak_lo_hz && c.leak_rate_hz <= r.leak_hi_hz);
    EXPECT_TRUE(c.refractory_us >= 10 && c.refractory_us <= 1000);
    EXPECT_TRUE(c.hot_pixel_fraction >= r.hot_fraction_lo &&
                c.hot_pixel_fraction <= r.hot_fraction_hi);
    EXPECT_EQ(c.log_eps, 0.01);
    min_c = std::min(min_c, c.contrast_on);
    max_c = std::max(max_c, c.contrast_on);
  }
  EXPECT_LT(min_c, 0.12);
  EXPECT_GT(max_c, 0.33);
}

// Ranges from YAML: given keys replace the base's pairs, the others are kept; bad pairs name the
// key and line.
TEST(EventSensorRanges, ParsedPairsReplaceOnlyTheirKeys) {
  EventSensorRanges base;
  base.contrast_lo = 0.3;
  base.contrast_hi = 0.55;
  const EventSensorRanges r = parseEventSensorRanges(
      "shot_noise_hz: [0.05, 0.9]\nrefractory_us: [20, 500]\n", "ranges.yaml", base);
  EXPECT_EQ(r.shot_lo_hz, 0.05);
  EXPECT_EQ(r.shot_hi_hz, 0.9);
  EXPECT_EQ(r.refractory_lo_us, 20.0);
  EXPECT_EQ(r.refractory_hi_us, 500.0);
  EXPECT_EQ(r.contrast_lo, 0.3);
  EXPECT_EQ(r.contrast_hi, 0.55);
  EXPECT_EQ(r.leak_lo_hz, base.leak_lo_hz);
  EXPECT_EQ(r.hot_rate_hi_hz, base.hot_rate_hi_hz);
  // Every key, and draws from the result stay inside it.
  const EventSensorRanges all = parseEventSensorRanges(
      "contrast: [0.2, 0.25]\ncontrast_ratio: [0.9, 1.1]\nmismatch: [0.01, 0.02]\n"
      "cutoff_hz: [300, 400]\nshot_noise_hz: [0.1, 0.2]\nleak_hz: [0.02, 0.03]\n"
      "refractory_us: [50, 60]\nhot_pixel_fraction: [0, 0]\nhot_pixel_rate_hz: [5, 6]\n",
      "ranges.yaml");
  std::mt19937_64 rng(5);
  for (int i = 0; i < 100; ++i) {
    const EventSensorConfig c = randomise(EventSensorConfig{}, rng, all);
    EXPECT_TRUE(c.contrast_on >= 0.2 && c.contrast_on <= 0.25);
    EXPECT_TRUE(c.cutoff_hz >= 300 && c.cutoff_hz <= 400);
    EXPECT_TRUE(c.shot_noise_rate_hz >= 0.1 && c.shot_noise_rate_hz <= 0.2);
    EXPECT_TRUE(c.refractory_us >= 50 && c.refractory_us <= 60);
    EXPECT_EQ(c.hot_pixel_fraction, 0.0);
  }
  const auto errorOf = [](const std::string& yaml) {
    try {
      (void)parseEventSensorRanges(yaml, "ranges.yaml");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(errorOf("shot_noise: [0.1, 0.2]\n").find("shot_noise"), std::string::npos);
  EXPECT_NE(errorOf("contrast: [0.5, 0.2]\n").find("above the high end"), std::string::npos);
  EXPECT_NE(errorOf("contrast: [0.2]\n").find("expected 2 numbers"), std::string::npos);
  EXPECT_NE(errorOf("leak_hz: [0, 0.2]\n").find("log-uniformly"), std::string::npos);
  EXPECT_NE(errorOf("mismatch: [0.1, 2]\n").find("out of range"), std::string::npos);
  EXPECT_NE(errorOf("\ncutoff_hz: [a, 2]\n").find("ranges.yaml:2"), std::string::npos);
  // Each end valid, but the OFF thresholds they draw are not: named with the file and line.
  EXPECT_NE(errorOf("contrast: [4.5, 5]\ncontrast_ratio: [1.2, 1.3]\n")
                .find("ranges.yaml:2: contrast_ratio: contrast [4.5, 5] times contrast_ratio"),
            std::string::npos)
      << errorOf("contrast: [4.5, 5]\ncontrast_ratio: [1.2, 1.3]\n");
}

}  // namespace
}  // namespace rallies::sim
