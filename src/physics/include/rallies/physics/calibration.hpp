#pragma once
// Calibration of the flight and table-contact constants on measured flights: a joint nonlinear
// least-squares fit (Ceres, Levenberg-Marquardt, Huber loss) of the global constants (drag,
// Magnus, table restitution and friction, and the height offset of the data's z axis) and of
// each flight's initial position and velocity, and optionally its spin with the measured spin as a
// prior. Evaluation refits each flight's initial state (and spin) on its pre-bounce part only and
// predicts through the bounce.
#include <string>
#include <vector>

#include "rallies/io/flights.hpp"
#include "rallies/physics/environment.hpp"

namespace rallies::physics {

/// How the measured spin vector is read, to find out which convention the data uses.
enum class SpinConvention {
  AsGiven,           ///< w as stored
  Negated,           ///< -w
  SwappedXY,         ///< (w_y, w_x, w_z): spin stored in a frame with x and y exchanged
  SwappedXYNegated,  ///< -(w_y, w_x, w_z)
  Ignored,           ///< spin set to zero (reference: what spin explains)
  Perpendicular,     ///< as given, less its component along the flight direction at the start
};
const char* toString(SpinConvention c);
/// The spin under a convention; `v_start` is the flight's initial velocity (for Perpendicular).
Vec3 applyConvention(SpinConvention c, const Vec3& w, const Vec3& v_start = Vec3::Zero());

/// The constants being fitted.
struct GlobalConstants {
  double k_drag_per_m = 0.14;
  double k_magnus = 0.004;
  double restitution = 0.88;
  double friction = 0.25;
  double z_offset_m = 0.02;  ///< added to the data's z to get the world's z (ball-centre height)
  /// Rotation (axis-angle, rad) from the frame the spin is stored in to the world frame, fitted
  /// when CalibrationOptions::fit_spin_rotation is set; zero means the frames agree.
  Vec3 spin_rotation = Vec3::Zero();
  /// True seconds per data second (the data's clock rate), fitted when fit_time_scale is set.
  double time_scale = 1.0;
  /// Small rotation (rad, about world x then y) of the data's frame against gravity, fitted when
  /// fit_tilt is set: world = R_y R_x data + (0, 0, z_offset).
  double tilt_x_rad = 0.0;
  double tilt_y_rad = 0.0;

  /// A measured point in the world frame.
  [[nodiscard]] Vec3 toWorld(const Vec3& data_p) const;
  /// A world point in the data's frame (inverse of toWorld).
  [[nodiscard]] Vec3 toData(const Vec3& world_p) const;

  /// The measured spin in the world frame under a convention, this rotation and the time scale.
  [[nodiscard]] Vec3 spinInWorld(SpinConvention c, const Vec3& measured,
                                 const Vec3& v_start = Vec3::Zero()) const;
  /// Factor on the measured spin magnitude, fitted when fit_spin_scale is set.
  double spin_scale = 1.0;
};
/// The textbook starting point quoted for comparison.
GlobalConstants textbookConstants();
Environment withConstants(Environment env, const GlobalConstants& g);

/// Where the first bounce lies in a flight: samples [0, first_after) are before it.
struct BounceSplit {
  bool has_bounce = false;
  std::size_t first_after = 0;  ///< index of the first sample at or after the bounce
  double t_bounce_s = 0;        ///< estimate from the samples around the minimum
};
/// Index one past the last sample before an impact that is not the table bounce (a hit by a
/// racket or a wall shows as a jump of the finite-difference velocity above `jump_mps`).
std::size_t usableEnd(const io::MeasuredFlight& f, const BounceSplit& split, double jump_mps = 3.0);

/// Finds the first table bounce: the first local minimum of z below `max_z_m` (data frame, where a
/// bounce lies near z = 0), followed by a rise of at least 2 cm within 100 ms.
BounceSplit findBounce(const io::MeasuredFlight& f, double max_z_m = 0.06);

struct CalibrationOptions {
  double post_fit_window_s = 0.15;   ///< post-bounce data used by the joint fit
  double post_eval_window_s = 0.10;  ///< post-bounce horizon of the reported error
  double huber_m = 0.005;            ///< Huber loss scale on position residuals
  int max_iterations = 100;
  int threads = 2;
  std::vector<SpinConvention> conventions{
      SpinConvention::AsGiven,          SpinConvention::Negated,       SpinConvention::SwappedXY,
      SpinConvention::SwappedXYNegated, SpinConvention::Perpendicular, SpinConvention::Ignored};
  bool fit_spin_rotation = false;  ///< also fit a rotation of the spin frame (3 parameters)
  /// Also fit a rotation of the spin frame about the vertical axis alone (1 parameter; implied
  /// by fit_spin_rotation).
  bool fit_spin_yaw = false;
  bool fit_time_scale = false;  ///< also fit the data's clock rate
  bool fit_tilt = true;         ///< also fit the tilt of the data's frame against gravity
  bool fit_spin_scale = true;   ///< also fit a factor on the measured spin
  /// When > 0, the evaluation refines each flight's spin on its pre-bounce samples with the
  /// measured spin as a Gaussian prior of this standard deviation (rad/s); 0 keeps it fixed.
  double spin_prior_radps = 0.0;
  /// The joint fit treats each flight's spin as a parameter too, with the measured spin (under
  /// the convention) as a Gaussian prior of fit_spin_prior_radps per component; off: the
  /// measured spin is held fixed (then spin_scale and a spin-frame rotation can be fitted).
  bool fit_flight_spins = false;
  double fit_spin_prior_radps = 100.0;
  /// Standard deviation (rad/s) of the priors above for the spin component along the flight's
  /// horizontal direction at its start, the one that leaves no trace before a bounce (w x v = 0);
  /// a small value holds it at the measured one. 0: the same as the other components.
  double along_spin_prior_radps = 0.0;
  double position_sigma_m = 0.004;  ///< position noise that weighs the spin prior
  bool verbose = false;             ///< progress lines on stderr
};

struct FlightEvaluation {
  std::string id;
  std::size_t samples = 0;
  std::size_t pre_samples = 0;
  std::size_t post_samples = 0;  ///< within the evaluation window
  bool has_bounce = false;
  double rms_pre_m = 0;   ///< initial state fitted on the pre-bounce part
  double rms_post_m = 0;  ///< predicted through the bounce from the pre-bounce fit alone
  /// The same error per world axis (x along the table, y across it, z up): the squares add up to
  /// rms_post_m squared.
  Vec3 rms_post_axes_m = Vec3::Zero();
  /// The mean of the same error (prediction minus measurement) per world axis: a shift common to
  /// the whole post-bounce part, with its sign.
  Vec3 mean_post_axes_m = Vec3::Zero();
  BallState initial;  ///< fitted pre-bounce initial state (world frame, at the first sample)
  double t0_s = 0;
};

struct EvaluationSummary {
  std::vector<FlightEvaluation> flights;
  double median_pre_m = 0;
  double median_post_m = 0;
  Vec3 median_post_axes_m = Vec3::Zero();  ///< median over flights of rms_post_axes_m, per axis
  /// Median over flights of the post-bounce RMS without its across-table (y) part: what the
  /// error would be if the sideways kick of the bounce were predicted exactly.
  double median_post_without_y_m = 0;
  double mean_pre_m = 0;
  double mean_post_m = 0;
  std::size_t flights_with_bounce = 0;
};

/// Refits each flight's initial state on its pre-bounce samples with the constants fixed, and
/// predicts the first `post_eval_window_s` after the bounce.
EvaluationSummary evaluateConstants(const std::vector<io::MeasuredFlight>& flights,
                                    const Environment& base, const GlobalConstants& g,
                                    SpinConvention convention, const CalibrationOptions& opt);

struct ConventionResult {
  SpinConvention convention = SpinConvention::AsGiven;
  GlobalConstants constants;
  double final_cost = 0;  ///< joint-fit cost (sum of Huber-robustified squared residuals, m^2)
  EvaluationSummary evaluation;
  int iterations = 0;
};

struct CalibrationResult {
  std::vector<ConventionResult> candidates;  ///< one per convention tried
  /// Index of the lowest median post-bounce error among the conventions that use the spin
  /// (Ignored is a reference only, unless it is the only one tried): prediction through the
  /// bounce is what the constants are for.
  std::size_t best = 0;
  EvaluationSummary textbook;  ///< textbook constants, spin as given
  [[nodiscard]] const ConventionResult& bestResult() const { return candidates.at(best); }
};

/// Fits the constants for each convention in `opt.conventions` and evaluates them.
CalibrationResult calibrate(const std::vector<io::MeasuredFlight>& flights, const Environment& base,
                            const CalibrationOptions& opt);

/// Summary statistics (medians, means) of a set of per-flight evaluations.
EvaluationSummary summarise(std::vector<FlightEvaluation> flights);

/// K-fold cross-validation: flight i is held out in fold i % folds; the constants (and the
/// convention) are fitted on the other flights and the held-out flights evaluated with them, so
/// every flight is evaluated once with constants that never saw it.
struct CrossValidation {
  EvaluationSummary held_out;
  std::vector<GlobalConstants> fold_constants;
  std::vector<SpinConvention> fold_conventions;
};
CrossValidation crossValidate(const std::vector<io::MeasuredFlight>& flights,
                              const Environment& base, const CalibrationOptions& opt, int folds);

/// Diagnostic of the spin convention: with the constants fixed, each flight's spin is fitted
/// freely (with its initial state) over the pre- and post-bounce samples; the linear map A with
/// w_fitted ~ A w_measured is then found by least squares over all flights and split by polar
/// decomposition A = R S into a rotation and a stretch.
struct SpinDiagnostic {
  std::vector<std::string> ids;
  std::vector<Vec3> measured_radps;  ///< world frame, as given
  std::vector<Vec3> fitted_radps;
  Mat3 map = Mat3::Identity();       ///< A
  Mat3 rotation = Mat3::Identity();  ///< R (det +1 if A preserves orientation)
  Mat3 stretch = Mat3::Identity();   ///< S (symmetric)
  double median_post_m = 0;          ///< post-bounce RMS with the freely fitted spins
  double median_angle_deg = 0;       ///< median angle between fitted and R * measured spin
};
SpinDiagnostic diagnoseSpin(const std::vector<io::MeasuredFlight>& flights, const Environment& base,
                            const GlobalConstants& g, const CalibrationOptions& opt);

/// Predicted ball positions at the flight's sample times from `initial` at `t0_s`, in the data's
/// frame (the z offset removed) so that they compare with the stored samples. Table contacts only.
std::vector<Vec3> predictFlight(const io::MeasuredFlight& f, const Environment& base,
                                const GlobalConstants& g, const BallState& initial, double t0_s);

}  // namespace rallies::physics
