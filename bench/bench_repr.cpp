// Event representations: the surface of a 5 ms window at 1.5 Mev/s on the full 1280 x 720 sensor
// (the detector issue's target: <= 0.2 ms per camera; the paper: 1.9 ms), float32 and FP16, and
// the window's advance at 400 Hz.
#include <benchmark/benchmark.h>

#include <random>

#include "rallies/repr/event_window.hpp"
#include "rallies/repr/surface.hpp"

namespace rallies::repr {
namespace {

std::vector<Event> stream(double seconds, double rate_mevps) {
  std::mt19937_64 rng(1);
  std::exponential_distribution<double> gap(rate_mevps);  // events per us
  std::uniform_int_distribution<int> ux(0, 1279), uy(0, 719), up(0, 1);
  std::vector<Event> ev;
  for (double t = 0; t < seconds * 1e6; t += gap(rng))
    ev.push_back(
        {TimeUs(t), std::uint16_t(ux(rng)), std::uint16_t(uy(rng)), std::int16_t(up(rng))});
  return ev;
}

void surfaceBench(benchmark::State& state, bool fp16) {
  const auto ev = stream(0.5, 1.5);
  EventWindow win(5000);
  win.accept(ev);
  SurfaceBuilder b(SurfaceConfig{}, fp16);
  TimeUs t = 10000;
  std::size_t events = 0;
  for (auto _ : state) {
    if (t > 490000) {
      state.PauseTiming();
      win = EventWindow(5000);
      win.accept(ev);
      t = 10000;
      state.ResumeTiming();
    }
    const auto w = win.advanceTo(t);
    b.build(w, t);
    events += w.size();
    benchmark::DoNotOptimize(b.touched());
    t += 2500;
  }
  state.counters["events_per_window"] =
      benchmark::Counter(double(events), benchmark::Counter::kAvgIterations);
}

void BM_Surface5msAt1p5Mevps(benchmark::State& state) {
  surfaceBench(state, false);
}
BENCHMARK(BM_Surface5msAt1p5Mevps)->Unit(benchmark::kMicrosecond);

void BM_SurfaceFp16_5msAt1p5Mevps(benchmark::State& state) {
  surfaceBench(state, true);
}
BENCHMARK(BM_SurfaceFp16_5msAt1p5Mevps)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rallies::repr

BENCHMARK_MAIN();
