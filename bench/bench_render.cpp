// Renderer speed for the ball's region of an event camera (a ball sub-step of the event
// simulation): a 40 mm ball 3 m from a 1280 x 720 camera with f = 850 px (about 5.7 px in
// radius) over the lab's static scene, with the outline's pixel coverage on and off, so that the
// two can be compared by ratio in one run.
#include <benchmark/benchmark.h>

#include <vector>

#include "rallies/sim/render.hpp"

namespace rallies::sim {
namespace {

void BM_RenderBallRegion(benchmark::State& state) {
  CameraModel cam;
  cam.name = "bench";
  cam.kind = CameraKind::Event;
  cam.width_px = 1280;
  cam.height_px = 720;
  cam.fx_px = cam.fy_px = 850;
  cam.cx_px = 640;
  cam.cy_px = 360;
  cam.world_from_camera = lookAt(Vec3(0, 0, 3.3), Vec3(0, 0, 0), Vec3::UnitX());
  const LabLook look = labLook('A');
  CameraRenderer r(cam, staticScene(look), look);
  r.setBallEdgeCoverage(state.range(0) != 0);
  Primitive ball = sphere(Vec3(0.1, 0.05, 0.3), kBallRadiusM, look.ball_rgb, 0);
  ball.texture = Texture::BallDots;
  const std::vector<Primitive> prims{ball};
  PreparedScene scene;
  r.prepare(prims, scene);
  const PixelRect rect = r.rectOf(ball);
  std::vector<float> out(std::size_t(rect.area()));
  for (auto _ : state) {
    r.renderLuma(rect, scene, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["px"] = double(rect.area());
  state.counters["per_px"] =
      benchmark::Counter(double(state.iterations()) * double(rect.area()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RenderBallRegion)->Arg(0)->Arg(1)->ArgName("coverage");

}  // namespace
}  // namespace rallies::sim

BENCHMARK_MAIN();
