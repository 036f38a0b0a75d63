#include "rallies/eval/sim_crops.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"
#include "rallies/physics/propagator.hpp"
#include "rallies/sim/event_camera_sim.hpp"
#include "rallies/sim/rally.hpp"

namespace rallies::eval {

namespace {

std::uint64_t splitMix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

void check(const SimCropOptions& o) {
  if (o.samples < 0) throw Error("simulated crops: samples must not be negative");
  if (!(o.focal_px > 0) || !(o.ball_radius_px > 0)) {
    throw Error("simulated crops: focal length and ball radius must be positive");
  }
  if (o.sensor_width_px < io::kCropSizePx || o.sensor_height_px < io::kCropSizePx) {
    throw Error("simulated crops: the sensor window must be at least 64 x 64 pixels");
  }
  if (!(o.speed_min_mps >= 0) || !(o.speed_max_mps >= o.speed_min_mps)) {
    throw Error("simulated crops: need 0 <= speed_min <= speed_max");
  }
  if (!(o.spin_max_rps >= 0) || !(o.vertical_speed_max_mps >= 0)) {
    throw Error("simulated crops: spin and vertical speed ranges must not be negative");
  }
  if (!(o.height_max_m >= o.height_min_m) || !(o.height_min_m > kBallRadiusM)) {
    throw Error("simulated crops: need ball radius < height_min <= height_max");
  }
  if (o.window_us <= 0 || o.warmup_us < 0 || o.label_interval_us < 0) {
    throw Error("simulated crops: window must be positive, warm-up and label interval >= 0");
  }
  if (o.label_lag_us < 0 || o.label_lag_us > o.window_us) {
    throw Error("simulated crops: the label lag (" + std::to_string(o.label_lag_us) +
                " us) must lie within the window (" + std::to_string(o.window_us) + " us)");
  }
  if (o.label_interval_us + o.label_lag_us > o.warmup_us + o.window_us) {
    throw Error(
        "simulated crops: the label interval plus the label lag must not exceed warm-up plus "
        "window");
  }
  sim::validate(o.sensor);
}

}  // namespace

double cameraDistance(double focal_px, double radius_px, double ball_radius_m) {
  // r = f R / sqrt(d^2 - R^2)  =>  d = R sqrt(1 + (f / r)^2).
  const double k = focal_px / radius_px;
  return ball_radius_m * std::sqrt(1.0 + k * k);
}

SimCropOptions realCropsCalibration(SimCropOptions o) {
  o.label_interval_us = 3500;
  o.label_lag_us = 500;
  o.sensor.cutoff_hz = 1500.0;
  o.sensor.cutoff_full_intensity = 0.5;
  // Relative to lab A's table, not to `base`'s: calibrating twice is calibrating once.
  o.look.table_rgb = sim::labLook('A').table_rgb * kRealCropsTableBrightness;
  o.sensor.contrast_on = o.sensor.contrast_off = 0.4;
  // Randomised (randomise_sensor) around these: thresholds 0.3-0.5, cut-off 800-3000 Hz.
  o.ranges.contrast_lo = 0.3;
  o.ranges.contrast_hi = 0.5;
  o.ranges.cutoff_lo_hz = 800.0;
  o.ranges.cutoff_hi_hz = 3000.0;
  return o;
}

SimCrop simulateCrop(const SimCropOptions& o, std::uint64_t index) {
  check(o);
  std::mt19937_64 rng(splitMix(splitMix(o.seed) ^ (index + 1)));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng); };

  const TimeUs t_end_us = o.warmup_us + o.window_us;  // the event window's end
  const TimeUs t_label_us = t_end_us - o.label_lag_us;
  const double t_label_s = double(t_label_us) * 1e-6;
  const double t_end_s = double(t_end_us) * 1e-6;
  // The ball at the label time, and its flight up to it.
  const Vec3 p_label(uniform(-o.ball_x_max_m, o.ball_x_max_m),
                     uniform(-o.ball_y_max_m, o.ball_y_max_m),
                     uniform(o.height_min_m, o.height_max_m));
  const double speed = uniform(o.speed_min_mps, o.speed_max_mps);
  const double heading = uniform(0.0, 2.0 * kPi);
  const Vec3 v(speed * std::cos(heading), speed * std::sin(heading),
               uniform(-o.vertical_speed_max_mps, o.vertical_speed_max_mps));
  std::normal_distribution<double> gauss(0.0, 1.0);
  Vec3 axis(gauss(rng), gauss(rng), gauss(rng));
  if (axis.norm() < 1e-9) axis = Vec3::UnitZ();
  const double spin_rps = uniform(0.0, o.spin_max_rps);
  const Vec3 w = axis.normalized() * (2.0 * kPi * spin_rps);
  const physics::BallState s0{p_label - v * t_label_s, v, w};
  physics::Environment env;
  env.flight = o.flight;
  const sim::Rally rally = sim::ballFlight(s0, t_end_s + 1e-3, env);
  const physics::BallState s_label = rally.trajectory.stateAt(t_label_s);

  // Camera straight above, beside the ball by up to lateral_max_m, at the chosen distance.
  const double d = cameraDistance(o.focal_px, o.ball_radius_px, kBallRadiusM);
  const double rho = std::min(o.lateral_max_m, 0.9 * d) * std::sqrt(unit(rng));
  const double phi = uniform(0.0, 2.0 * kPi);
  const Vec3 centre =
      s_label.p_m + Vec3(rho * std::cos(phi), rho * std::sin(phi), std::sqrt(d * d - rho * rho));
  CameraModel cam;
  cam.name = "crop";
  cam.kind = CameraKind::Event;
  cam.width_px = o.sensor_width_px;
  cam.height_px = o.sensor_height_px;
  cam.fx_px = cam.fy_px = o.focal_px;
  cam.world_from_camera = lookAt(centre, centre - Vec3::UnitZ(), Vec3::UnitX());
  const auto uv0 = project(cam, s_label.p_m);  // with the principal point at (0, 0)
  if (!uv0) throw Error("simulated crops: the ball is behind the camera");
  cam.cx_px = std::round(0.5 * cam.width_px - uv0->x());
  cam.cy_px = std::round(0.5 * cam.height_px - uv0->y());

  SimCrop out;
  out.sensor = o.randomise_sensor ? sim::randomise(o.sensor, rng, o.ranges) : o.sensor;
  const std::uint64_t sensor_seed = rng();
  const sim::CameraRenderer renderer(cam, sim::staticScene(o.look), o.look);
  const sim::DynamicScene scene(rally, {}, o.look);
  const auto rec =
      sim::simulateEventCamera(renderer, scene, out.sensor, sensor_seed, 0, t_end_us + 1);

  const sim::BallView now = sim::viewBall(renderer, scene, t_label_s);
  const sim::BallView before =
      sim::viewBall(renderer, scene, double(t_label_us - o.label_interval_us) * 1e-6);
  // Pixel-index coordinates (the centre of pixel x is at x), as the real set's labels.
  const Vec2 prev = before.centre_px - Vec2(0.5, 0.5);
  const int x0 = int(std::lround(prev.x())) - 31;
  const int y0 = int(std::lround(prev.y())) - 31;
  out.crop.centre_px = now.centre_px - Vec2(0.5 + x0, 0.5 + y0);
  for (const auto& e : rec.events) {
    if (e.t_us < t_end_us - o.window_us || e.t_us > t_end_us) continue;
    const int c = int(e.x) - x0, r = int(e.y) - y0;
    if (c < 0 || r < 0 || c >= io::kCropSizePx || r >= io::kCropSizePx) continue;
    out.crop.set(c, r);
    ++out.events;
  }
  out.contacts =
      std::size_t(std::count_if(rally.contacts.begin(), rally.contacts.end(),
                                [&](const physics::ContactEvent& c) { return c.t_s <= t_end_s; }));
  out.speed_mps = s_label.v_mps.norm();
  out.spin_rps = spin_rps;
  out.radius_px = now.radius_px;
  out.image_velocity_px_per_ms = now.velocity_px_per_ms;
  out.image_speed_px_per_ms = now.velocity_px_per_ms.norm();
  return out;
}

io::EventCrop thinBallInterior(const SimCrop& c, const SimCropOptions& o, double keep,
                               std::mt19937_64& rng, double inset_px) {
  if (!(keep >= 0.0 && keep <= 1.0))
    throw Error("interior thinning: the kept share must lie in [0, 1]");
  if (!(inset_px >= 0.0)) throw Error("interior thinning: the inset must not be negative");
  io::EventCrop out = c.crop;
  const double r = c.radius_px - inset_px;
  if (r <= 0) return out;
  // Where the ball is at the window's start and end; the label is label_lag_us before the end.
  const Vec2 v = c.image_velocity_px_per_ms;
  const Vec2 end = c.crop.centre_px + v * (double(o.label_lag_us) * 1e-3);
  const Vec2 start = end - v * (double(o.window_us) * 1e-3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int y = 0; y < io::kCropSizePx; ++y)
    for (int x = 0; x < io::kCropSizePx; ++x) {
      if (!c.crop.at(x, y)) continue;
      const Vec2 p(x, y);
      if ((p - start).norm() >= r || (p - end).norm() >= r) continue;
      if (u(rng) >= keep) out.set(x, y, false);
    }
  return out;
}

std::vector<SimCrop> simulateCrops(const SimCropOptions& o) {
  check(o);
  std::vector<SimCrop> out;
  out.reserve(std::size_t(o.samples));
  for (int i = 0; i < o.samples; ++i) out.push_back(simulateCrop(o, std::uint64_t(i)));
  return out;
}

}  // namespace rallies::eval
