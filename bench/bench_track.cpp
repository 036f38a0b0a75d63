// Tracking speed: an EKF step (predict 2.5 ms + position update), the same with a velocity update,
// and a bounce prediction 200 ms ahead with its covariance. Targets (the tracking issue): update
// <= 20 us, prediction <= 200 us on this machine.
#include <benchmark/benchmark.h>

#include "rallies/track/ekf.hpp"
#include "rallies/track/prediction.hpp"

namespace rallies::track {
namespace {

const physics::BallState kShot{Vec3(-1.4, 0.1, 0.30), Vec3(7.0, -0.4, 1.5), Vec3(20, 120, -30)};

BallEstimate start() {
  BallEstimate e;
  e.state = kShot;
  e.cov = Mat9::Identity() * 1e-4;
  return e;
}

// Filter steps along a simulated flight at 400 Hz, restarting every 300 ms.
void ekfSteps(benchmark::State& state, bool velocity) {
  const physics::Propagator truth{physics::Environment{}};
  BallEkf ekf;
  ekf.initialise(start());
  double t = 0;
  physics::BallState s = kShot;
  for (auto _ : state) {
    if (t > 0.3) {
      ekf.initialise(start());
      t = 0;
      s = kShot;
    }
    s = truth.propagate(s, t, t + 0.0025).state;
    t += 0.0025;
    benchmark::DoNotOptimize(ekf.updatePosition(t, s.p_m, Mat3::Identity() * 4e-6));
    if (velocity) benchmark::DoNotOptimize(ekf.updateVelocity(t, s.v_mps, Mat3::Identity() * 0.04));
  }
}

void BM_EkfStepPosition(benchmark::State& state) {
  ekfSteps(state, false);
}
BENCHMARK(BM_EkfStepPosition)->Unit(benchmark::kMicrosecond);

void BM_EkfStepPositionVelocity(benchmark::State& state) {
  ekfSteps(state, true);
}
BENCHMARK(BM_EkfStepPositionVelocity)->Unit(benchmark::kMicrosecond);

void BM_PredictBounceWithCovariance200ms(benchmark::State& state) {
  const physics::Propagator p{physics::Environment{}};
  const auto first = p.untilContact(kShot, 0.0, 2.0, physics::maskOf(physics::ContactType::Table));
  BallEstimate e = start();
  e.t_s = first.contact.t_s - 0.2;
  e.state = p.propagate(kShot, 0.0, e.t_s).state;
  for (auto _ : state) benchmark::DoNotOptimize(predictBounce(p, e, 1.0));
}
BENCHMARK(BM_PredictBounceWithCovariance200ms)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rallies::track

BENCHMARK_MAIN();
