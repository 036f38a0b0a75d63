// Event pixel model speed: updating a 200x200 region (static, and with a moving edge), and the
// noise of a 1280x720 sensor over 1 ms. Counters give the time per pixel.
#include <benchmark/benchmark.h>

#include <vector>

#include "rallies/sim/event_sensor.hpp"

namespace rallies::sim {
namespace {

constexpr int kRegion = 200;

benchmark::Counter perPixel(double pixels) {
  return benchmark::Counter(pixels, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

/// The same image again and again: every pixel takes the fast path.
void BM_UpdateStatic200(benchmark::State& state) {
  EventSensor s(kRegion, kRegion, EventSensorConfig{}, 1);
  std::vector<float> img(kRegion * kRegion);
  for (int i = 0; i < kRegion * kRegion; ++i) img[i] = 0.2f + 0.6f * float(i % 97) / 97.0f;
  s.reset(img.data(), 0);
  TimeUs t = 0;
  for (auto _ : state) {
    t += 100;
    s.update(0, 0, kRegion, kRegion, img.data(), t);
  }
  benchmark::DoNotOptimize(s.pendingCount());
  state.counters["per_px"] = perPixel(double(state.iterations()) * kRegion * kRegion);
}
BENCHMARK(BM_UpdateStatic200);

/// A bright vertical edge (2 px ramp) moving one pixel per 100 us update, with the default
/// 400 Hz low-pass: the columns behind the edge are still settling. Draining is not timed.
void BM_UpdateMovingEdge200(benchmark::State& state) {
  EventSensor s(kRegion, kRegion, EventSensorConfig{}, 1);
  constexpr int kFrames = kRegion;
  std::vector<std::vector<float>> frames(kFrames, std::vector<float>(kRegion * kRegion));
  for (int f = 0; f < kFrames; ++f) {
    for (int y = 0; y < kRegion; ++y) {
      for (int x = 0; x < kRegion; ++x) {
        const float d = float(x - f);
        const float a = d < -1.0f ? 1.0f : (d > 1.0f ? 0.0f : 0.5f * (1.0f - d));
        frames[f][y * kRegion + x] = 0.1f + 0.7f * a;
      }
    }
  }
  s.reset(frames[0].data(), 0);
  std::vector<Event> out;
  TimeUs t = 0;
  int f = 0;
  std::size_t events = 0;
  for (auto _ : state) {
    t += 100;
    f = (f + 1) % kFrames;
    s.update(0, 0, kRegion, kRegion, frames[f].data(), t);
    state.PauseTiming();  // drain (sorting) is timed apart
    out.clear();
    s.drain(t, out);
    events += out.size();
    state.ResumeTiming();
  }
  state.counters["per_px"] = perPixel(double(state.iterations()) * kRegion * kRegion);
  state.counters["events_per_update"] = double(events) / double(state.iterations());
}
BENCHMARK(BM_UpdateMovingEdge200);

/// Shot noise, leak and hot pixels (defaults) over a 1280x720 sensor for 1 ms, drained.
void BM_AddNoise1280x720_1ms(benchmark::State& state) {
  EventSensor s(1280, 720, EventSensorConfig{}, 1);
  std::vector<Event> out;
  TimeUs t = 0;
  for (auto _ : state) {
    s.addNoise(t, t + 1000);
    t += 1000;
    out.clear();
    s.drain(t, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["per_px"] = perPixel(double(state.iterations()) * 1280 * 720);
  state.counters["events_per_ms"] = double(s.eventCount().noise()) / double(state.iterations());
}
BENCHMARK(BM_AddNoise1280x720_1ms);

}  // namespace
}  // namespace rallies::sim

BENCHMARK_MAIN();
