#pragma once
// Spin from the dotted ball (the paper's section III-B, after SpinDOE): the dots found on a
// frame-camera detection (FrameBallDetector::findDots) become directions on the ball in the world
// frame, are identified against the known pattern by geometric hashing on the angle between two
// dots, give the ball's orientation (Kabsch), and the orientations of a free flight give its spin
// (a constant-spin rotation model fitted robustly to all of them).
//
// At 200 Hz the rotation between two frames is only known modulo a full turn: spins w and
// w + k 200 rps about the same axis (k any integer, negative k reversing the direction) give the
// same frames. Every such candidate up to `max_spin_rps` is fitted; when the frames are unevenly
// spaced (dropped frames) the fit itself separates them, otherwise the trajectory does: the
// Magnus acceleration each candidate predicts is compared with the one the flight's polynomial
// fit shows. A flight where neither separates the candidates is flagged, not guessed.
#include <cstdint>
#include <span>
#include <vector>

#include "rallies/core/camera.hpp"
#include "rallies/core/types.hpp"
#include "rallies/label/frame_detector.hpp"
#include "rallies/physics/ball.hpp"

namespace rallies::label {

struct SpinConfig {
  bool enabled = true;
  DotDetectorConfig dots;
  double hash_bin_rad = 2.0 * kPi / 180.0;  ///< bins of the angle between two pattern dots
  /// Two observed dots match a pattern pair when their angles differ by at most this.
  double pair_tolerance_rad = 4.0 * kPi / 180.0;
  /// An observed dot is explained by the rotated pattern when a dot lies within this.
  double inlier_rad = 6.0 * kPi / 180.0;
  int min_inliers = 4;          ///< dots an orientation must explain
  int min_orientations = 4;     ///< per flight, after outliers
  double max_spin_rps = 160.0;  ///< the largest spin a candidate may have
  /// Orientations further than this from the fitted rotation are outliers.
  double outlier_rad = 12.0 * kPi / 180.0;
  /// The best candidate wins when the next one's Magnus mismatch exceeds its own by this.
  double magnus_margin_mps2 = 1.5;
  /// ...and by this factor: a flight whose fitted acceleration no candidate explains (a short
  /// flight's cubic, a few points over 30 ms) cannot tell them apart.
  double magnus_ratio = 2.0;
  /// Cameras' mid-exposure times must agree within this to pool their dots in one orientation.
  TimeUs pool_tolerance_us = 20;
};

/// Checks ranges; throws Error naming the field.
void validate(const SpinConfig& config);

/// Unit vectors (world frame) from the ball's centre to the dots seen at `dots_px` by `camera`.
/// The ball's centre is taken on the ray through `ball_centre_px` (its detected image centre,
/// precise across the line of sight) at the depth of `ball_centre_m` (the trajectory fit's, which
/// knows the depth). A ray that misses the sphere gives the direction of its closest point.
std::vector<Vec3> dotDirections(const CameraModel& camera, std::span<const Vec2> dots_px,
                                const Vec2& ball_centre_px, const Vec3& ball_centre_m,
                                double radius_m = kBallRadiusM);

/// The rotation R minimising sum w_i |R body_i - world_i|^2 (Kabsch); equal weights when
/// `weights` is empty. Needs at least two non-parallel pairs.
Mat3 kabsch(std::span<const Vec3> body, std::span<const Vec3> world,
            std::span<const double> weights = {});

/// One orientation of the ball.
struct OrientationEstimate {
  bool ok = false;
  Mat3 world_from_ball = Mat3::Identity();
  int observed = 0;    ///< dots given
  int inliers = 0;     ///< dots the pattern explains
  double rms_rad = 0;  ///< angle between the inliers and their pattern dots
  /// Inliers of the best hypothesis more than 20 degrees away from the winner (ambiguity).
  int runner_up_inliers = 0;
};

/// Identifies observed dots against a pattern (geometric hashing on pair angles) and returns the
/// orientation that explains the most of them, refined by Kabsch on its inliers. Not ok when
/// fewer than `min_inliers` are explained or a different rotation explains as many.
class DotPatternMatcher {
 public:
  /// `pattern`: unit vectors of the dots in the ball's frame. Throws Error for fewer than 3.
  explicit DotPatternMatcher(std::vector<Vec3> pattern, const SpinConfig& config = {});
  [[nodiscard]] OrientationEstimate match(std::span<const Vec3> observed_world) const;
  [[nodiscard]] const std::vector<Vec3>& pattern() const { return pattern_; }

 private:
  std::vector<Vec3> pattern_;
  SpinConfig config_;
  std::vector<std::vector<std::pair<int, int>>> bins_;  ///< pattern pairs by quantised angle
};

/// An orientation at a time (mid-exposure).
struct TimedOrientation {
  TimeUs t_us = 0;
  Mat3 world_from_ball = Mat3::Identity();
};

enum class SpinStatus : std::uint8_t {
  Ok,         ///< one candidate fits and explains the flight
  Ambiguous,  ///< several aliases fit and the trajectory cannot tell them apart: flagged
  TooFew,     ///< fewer than min_orientations consistent orientations
};
const char* toString(SpinStatus status);

/// The flight's measured motion at a few times, for telling aliases apart by their Magnus force.
struct FlightKinematics {
  std::vector<Vec3> v_mps;
  std::vector<Vec3> a_mps2;
};

struct SpinEstimate {
  SpinStatus status = SpinStatus::TooFew;
  Vec3 w_radps = Vec3::Zero();         ///< the best candidate (also when Ambiguous)
  int orientations = 0;                ///< given
  int used = 0;                        ///< not outliers of the fit
  double rms_rad = 0;                  ///< of the used orientations against the fitted rotation
  int candidates = 0;                  ///< aliases up to max_spin_rps that fit
  double magnus_mismatch_mps2 = 0;     ///< RMS, best candidate; 0 without kinematics
  double runner_up_mismatch_mps2 = 0;  ///< next candidate; 0 when there is none
};

/// The spin of one free flight from its orientations (any order). `kinematics` may be null (no
/// trajectory): then several fitting aliases give Ambiguous.
SpinEstimate regressSpin(std::span<const TimedOrientation> orientations, const SpinConfig& config,
                         const physics::FlightParams& flight,
                         const FlightKinematics* kinematics = nullptr);

/// Rotation vector (axis times angle in [0, pi]) of a rotation matrix, and back.
Vec3 rotationLog(const Mat3& R);
Mat3 rotationExp(const Vec3& phi);

}  // namespace rallies::label
