#pragma once
// Simulated event crops in the representation of the real set `tuebingen-event-crops`
// (io::EventCrop): a ball flying over the table, seen from above by an event camera at the
// distance where its apparent radius is `ball_radius_px`, simulated with sim::simulateEventCamera;
// the events of the last `window_us` before the label time, in a 64 x 64 crop centred on the
// ball's position `label_interval_us` earlier, as binary occupancy of either polarity.
//
// Each sample is its own short flight (warm-up, then the window), drawn from its own random
// stream (seed and sample index), so that a sample does not depend on how many are drawn:
//
// - ball centre at the label time: x uniform in +-ball_x_max_m, y in +-ball_y_max_m, height
//   above the table uniform in [height_min_m, height_max_m];
// - velocity: horizontal speed uniform in [speed_min_mps, speed_max_mps] with a uniform heading,
//   vertical speed uniform in +-vertical_speed_max_mps; the flight is sim::ballFlight's, through
//   the table's, the net's and the floor's contacts (a ball low over the net may meet it);
// - spin: magnitude uniform in [0, spin_max_rps] rev/s about a uniformly random axis;
// - camera: optical axis straight down, optical centre `lateral_max_m` at most beside the ball
//   (uniform over a disc) and as high above it as makes the distance `cameraDistance()`; only a
//   sensor_width_px x sensor_height_px window of the sensor around the ball is simulated (the
//   principal point is shifted by a whole number of pixels so that the ball lies near its middle);
// - sensor: `sensor`, or a draw of sim::randomise(sensor) per sample when `randomise_sensor`.
#include <cstdint>
#include <random>
#include <vector>

#include "rallies/io/event_crops.hpp"
#include "rallies/physics/ball.hpp"
#include "rallies/sim/event_sensor.hpp"
#include "rallies/sim/scene.hpp"

namespace rallies::eval {

struct SimCropOptions {
  int samples = 300;
  std::uint64_t seed = 1;
  double focal_px = 850.0;      ///< EVK4 with the lab's lenses
  double ball_radius_px = 8.0;  ///< apparent radius the camera distance is chosen for
  int sensor_width_px = 160;    ///< simulated window of the sensor
  int sensor_height_px = 160;
  double speed_min_mps = 3.0;  ///< horizontal speed range
  double speed_max_mps = 10.0;
  double vertical_speed_max_mps = 1.0;
  double spin_max_rps = 100.0;
  double ball_x_max_m = 1.1;  ///< ball positions over the table
  double ball_y_max_m = 0.6;
  double height_min_m = 0.10;  ///< ball centre above the table surface
  double height_max_m = 0.40;
  double lateral_max_m = 0.25;      ///< optical centre beside the ball
  TimeUs warmup_us = 6000;          ///< flight before the window (the sensor settles)
  TimeUs window_us = 1000;          ///< events of this window before the label time
  TimeUs label_interval_us = 1000;  ///< the crop is centred on the ball this long before
  /// The label is the ball's centre this long before the window's end (0: at its end, as the
  /// simulator's own labels; window_us / 2: at its middle).
  TimeUs label_lag_us = 0;
  sim::EventSensorConfig sensor;
  bool randomise_sensor = false;
  sim::EventSensorRanges ranges;
  sim::LabLook look = sim::labLook('A');
  physics::FlightParams flight;  ///< the ball's flight model (drag, Magnus, gravity)
};

/// The table's colour relative to sim::labLook('A') in realCropsCalibration().
inline constexpr double kRealCropsTableBrightness = 2.0;

/// `base` with the settings calibrated on the whole real set `tuebingen-event-crops` (median
/// active pixels, the mean crop's shape in the frame of the motion, leading reach, centre offset;
/// see docs/simulation.md, "Realism against real event crops"):
/// - label interval 3.5 ms: the crops' centre offsets (median 9.1 px) for the 3 to 10 m/s of
///   `base` (the real set does not record the time between its labels);
/// - label lag 0.5 ms: the real labels sit at the middle of their 1 ms window, not at its end
///   (the real mean crop has equal leading and trailing crescents at about -8 and +7 px around
///   the label);
/// - photoreceptor cut-off 1500 Hz, proportional to the intensity below I = 0.5
///   (cutoff_full_intensity): the leading edge reaches the ball's outline, dark pixels lag;
/// - ball-to-background contrast: the table kRealCropsTableBrightness times lab A's (luminance
///   0.23 under the ball's 0.53, a log contrast of 0.83 instead of 1.52);
/// - thresholds C+ = C- = 0.4;
/// - with randomise_sensor, thresholds drawn from 0.3-0.5 and cut-offs from 800-3000 Hz (the
///   other ranges as sim::EventSensorRanges' defaults).
SimCropOptions realCropsCalibration(SimCropOptions base = {});

/// One simulated crop with what produced it.
struct SimCrop {
  io::EventCrop crop;    ///< centre_px: the true ball centre at the label time
  double speed_mps = 0;  ///< |v| at the label time
  double spin_rps = 0;
  double radius_px = 0;  ///< apparent radius at the label time
  double image_speed_px_per_ms = 0;
  Vec2 image_velocity_px_per_ms = Vec2::Zero();
  std::uint64_t events = 0;  ///< events in the crop during the window (before binarising)
  /// Contacts (net, table) of the ball's flight up to the window's end (sim::ballFlight).
  std::size_t contacts = 0;
  sim::EventSensorConfig sensor;
};

/// Distance from the optical centre to the ball centre at which a ball of radius
/// `ball_radius_m` on the optical axis has the apparent radius `radius_px` (see
/// core::apparentRadius: r = f R / sqrt(d^2 - R^2)).
double cameraDistance(double focal_px, double radius_px, double ball_radius_m);

/// Sample `index` of the set described by `options` (samples, seed: see the file comment).
SimCrop simulateCrop(const SimCropOptions& options, std::uint64_t index);
/// Samples 0 .. options.samples - 1.
std::vector<SimCrop> simulateCrops(const SimCropOptions& options);

/// `crop` with the ball's interior thinned (a training augmentation, `rallies train --sim-crops
/// --interior-thinning`): each active pixel that lies more than `inset_px` inside the ball's
/// outline both at the window's start and at its end (`options.window_us`, `label_lag_us`; the
/// ball moving at its image velocity, index convention) is kept with probability `keep`, drawn
/// from `rng` per such pixel. The real crops hold fewer events inside the ball's disc than the
/// simulated ones (results.md: a share of 0.49 against 0.73), their ball's interior being
/// quieter; the outline and whatever lies outside it are left as they are.
io::EventCrop thinBallInterior(const SimCrop& crop, const SimCropOptions& options, double keep,
                               std::mt19937_64& rng, double inset_px = 2.0);

}  // namespace rallies::eval
