#pragma once
// The tracking evaluation (the paper's section V-B): segments with a table bounce, measurements
// from the event cameras (positions, optionally velocities) or the frame cameras, the EKF
// initialised by Levenberg-Marquardt over an initialisation interval, and the error of the
// bounce predicted a given time ahead. Also the update-rate study and real measured flights.
//
// Until the learned detector exists, event-camera measurements are the exact projections with
// Gaussian noise at the paper's detector errors (Table V: 0.75 px localisation MAE, 0.93 px/ms
// velocity MAE), triangulated across the rig's event cameras. The truth flies with perturbed
// drag and Magnus constants (`mismatch`) so that the filter's model is not exactly the world's.
#include <filesystem>
#include <functional>
#include <vector>

#include "rallies/core/rig.hpp"
#include "rallies/io/flights.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/track/ekf.hpp"
#include "rallies/track/init.hpp"

namespace rallies::eval {

struct TrackingEvalConfig {
  Rig rig;
  sim::RallyPreset preset;
  physics::Environment environment;  ///< the filter's model
  std::uint64_t seed = 1;
  std::size_t segments = 100;
  double rate_hz = 400;                    ///< event-camera measurement rate
  double pixel_sigma_px = 0.6;             ///< per axis: 2D MAE 0.75 px
  double velocity_sigma_px_per_ms = 0.74;  ///< per axis: 2D MAE 0.93 px/ms
  double frame_rate_hz = 200;              ///< frame-camera pseudo ground truth
  double frame_sigma_m = 0.0006;           ///< per axis (labelling check: 0.8 mm mean 3D error)
  std::vector<double> init_ms{6, 10, 15, 20};
  std::vector<double> horizons_ms{50, 100, 150, 200};
  std::vector<double> rates_hz{100, 200, 400, 600, 800, 1000};
  double rate_study_init_ms = 10;
  double rate_study_horizon_ms = 100;
  double mismatch = 0.05;          ///< the truth's drag is this share higher, its Magnus lower
  double spin_sigma_radps = 30.0;  ///< per axis, for the source with spin measurements
  track::EkfConfig ekf;
  track::InitConfig init;  ///< the filter's initialisation (its spin prior)
};

/// Error statistics of bounce predictions.
struct BounceErrors {
  double error_cm_mean = 0;  ///< 3D distance of the predicted bounce point from the true one
  double error_cm_std = 0;
  double rmse_cm = 0;
  double dt_ms_mean = 0;  ///< predicted minus true bounce time
  double dt_ms_std = 0;
  int n = 0;
  int failed = 0;  ///< no prediction (too few measurements, no bounce predicted)
};

enum class MeasurementSource : std::uint8_t {
  EventPositionVelocity,
  EventPosition,
  FramePosition,
  EventPositionVelocitySpin,  ///< plus a spin measurement (the labelling pipeline's, as the paper)
};
inline constexpr int kMeasurementSources = 4;
const char* toString(MeasurementSource s);

struct TrackingEvalResult {
  std::size_t segments = 0;
  std::vector<double> init_ms;
  std::vector<double> horizons_ms;
  /// [source][init][horizon]
  std::vector<std::vector<std::vector<BounceErrors>>> table;
  struct RatePoint {
    double rate_hz = 0;
    BounceErrors position_velocity;
    BounceErrors position;
  };
  std::vector<RatePoint> rates;
  double wall_s = 0;
};

TrackingEvalResult evaluateTracking(const TrackingEvalConfig& config,
                                    const std::function<void(double)>& progress = {});

/// Real flights: each flight's bounce (its lowest measured point near the table, refined by a
/// quadratic through the points before it) predicted from the measurements up to `horizon`
/// before it, after an initialisation over `init_ms`. `z_offset_m` is added to the data's z
/// (SpinDOE's z is the centre height minus the radius). With `spin_sigma_radps` > 0 the flight's
/// measured spin is a measurement too, with that noise per axis.
struct RealFlightEval {
  std::vector<double> horizons_ms;
  std::vector<BounceErrors> errors;
  std::size_t flights = 0;
  std::size_t usable = 0;  ///< flights with a bounce and enough measurements before it
  double position_sigma_m = 0;
};
RealFlightEval evaluateRealFlights(const std::vector<io::MeasuredFlight>& flights,
                                   const physics::Environment& environment,
                                   const std::vector<double>& horizons_ms, double init_ms,
                                   double position_sigma_m, const track::EkfConfig& ekf = {},
                                   double z_offset_m = 0.02, double spin_sigma_radps = 0.0,
                                   const track::InitConfig& init = {});

/// The update-rate figure (the paper's Fig. 4): bounce error and timing spread against rate.
void drawRateStudy(const TrackingEvalResult& result, const std::filesystem::path& png);

}  // namespace rallies::eval
