// Propagator speed: free-flight steps per second, and the time to predict a bounce 200 ms ahead.
#include <benchmark/benchmark.h>

#include "rallies/physics/propagator.hpp"

namespace rallies::physics {
namespace {

const BallState kShot{Vec3(-1.6, 0.1, 0.35), Vec3(7.0, -0.3, 0.6), Vec3(20, 180, -40)};

void BM_Rk4Step(benchmark::State& state) {
  const FlightParams f;
  BallState s = kShot;
  for (auto _ : state) {
    s = rk4Step(f, s, 1e-3);
    benchmark::DoNotOptimize(s);
    if (s.p_m.z() < -1.0) s = kShot;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Rk4Step);

/// Time to the next table bounce from a state about 200 ms before it, with the contact located
/// inside the step.
void BM_PredictBounce200ms(benchmark::State& state) {
  const Propagator p{Environment{}};
  // Find the state 200 ms before the bounce of kShot once.
  const auto first = p.untilContact(kShot, 0.0, 2.0, maskOf(ContactType::Table));
  const double t_start = first.contact.t_s - 0.2;
  const BallState start = p.propagate(kShot, 0.0, t_start).state;
  for (auto _ : state) {
    const auto r = p.untilContact(start, t_start, t_start + 1.0, maskOf(ContactType::Table));
    benchmark::DoNotOptimize(r);
  }
  state.counters["horizon_ms"] = 1e3 * (first.contact.t_s - t_start);
}
BENCHMARK(BM_PredictBounce200ms)->Unit(benchmark::kMicrosecond);

void BM_TableRebound(benchmark::State& state) {
  const ContactParams c{0.9, 0.2};
  BallState s{Vec3::Zero(), Vec3(5, 1, -3), Vec3(10, 100, 20)};
  for (auto _ : state) {
    auto r = rebound(s, Vec3::UnitZ(), Vec3::Zero(), c, kBallRadiusM);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_TableRebound);

}  // namespace
}  // namespace rallies::physics

BENCHMARK_MAIN();
