#pragma once
// The robot preset's machines, for rendering: a 6-axis arm holding a racket (a kinematic model
// with the proportions of a Staubli TX2-60L: spherical wrist, 400 mm upper arm, 450 mm forearm)
// that follows its racket timeline by inverse kinematics, and the ball cannon. This is kinematics
// for pictures and events, not a controller; the robot planner of the pipeline is separate.
#include <array>
#include <vector>

#include "rallies/sim/player.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/scene.hpp"

namespace rallies::sim {

using ArmJoints = std::array<double, 6>;  ///< radians, axes 1 to 6

/// Geometry of the arm (metres, radians). Zero joints: upper arm vertical, forearm and tool
/// pointing along the base's forward axis (base_yaw_rad about z from +x).
struct ArmGeometry {
  Vec3 base_m{2.15, 0.0, -0.10};  ///< foot of axis 1, on a 0.66 m pedestal 0.78 m behind B's end
  double base_yaw_rad = kPi;      ///< forward axis of the base: -x (towards the table from B)
  double shoulder_height_m = 0.375;
  double upper_arm_m = 0.400;
  double forearm_m = 0.450;  ///< elbow to wrist centre
  double flange_m = 0.070;   ///< wrist centre to tool flange
  double handle_m = 0.16;    ///< flange to the blade's centre, along the tool axis
  double racket_radius_m = 0.075;
  /// Joint limits (TX2-60L data sheet ranges, rounded).
  ArmJoints lower{-3.14, -2.22, -2.44, -4.71, -2.01, -4.71};
  ArmJoints upper{3.14, 2.22, 2.44, 4.71, 2.36, 4.71};
};

/// Joint positions of the arm, world frame: base, shoulder, elbow, wrist centre, flange, racket
/// centre; `tool` is the world from tool-frame rotation (x along the handle, z the blade normal).
struct ArmPose {
  Vec3 base, shoulder, elbow, wrist, flange, racket;
  Mat3 tool = Mat3::Identity();
};
ArmPose forwardKinematics(const ArmGeometry& g, const ArmJoints& q);

struct ArmIkResult {
  ArmJoints q{};
  double position_error_m = 0;  ///< racket centre to target
  double normal_error_rad = 0;  ///< blade normal to target normal
};
/// Joints that put the racket's centre at `centre` with its blade normal along `normal`, by
/// damped least squares from `seed`, within the joint limits: first with a pull of `pull` (metres
/// per radian) towards `seed`, which picks the solution among the redundant ones (the racket may
/// turn about its normal), then without it, so that the pose is not biased. A target out of
/// reach gives the closest pose found, with its errors.
ArmIkResult solveArmIk(const ArmGeometry& g, const Vec3& centre, const Vec3& normal,
                       const ArmJoints& seed, double pull = 1e-3);

/// The robot at one end of the table, animated from its racket timeline: the racket's path is a
/// person's (RacketTimeline); the arm follows it by inverse kinematics, solved at construction
/// every 2 ms over [t0, t1] from the previous solution (least joint motion) and interpolated
/// linearly in joint space between.
class RobotAnimator {
 public:
  static constexpr double kGridS = 0.002;
  /// `geometry` as for B's end (the default's base stands behind B's end line); at A's end it is
  /// mirrored through x = 0. Throws Error when t1 < t0.
  RobotAnimator(Side side, std::vector<RacketHit> hits, double t0_s, double t1_s,
                ArmGeometry geometry = {});

  [[nodiscard]] physics::RacketState racketAt(double t_s) const;
  /// The arm's joints at t (held before t0 and after t1), with the racket's error against its
  /// timeline there.
  [[nodiscard]] ArmIkResult jointsAt(double t_s) const;
  /// Appends the pedestal, links and racket at time t, tagged with `object`.
  void primitives(double t_s, int object, std::vector<Primitive>& out) const;
  [[nodiscard]] const ArmGeometry& geometry() const { return geometry_; }
  [[nodiscard]] Side side() const { return side_; }

 private:
  /// The grid's joints interpolated at t (no error computation: the render path).
  [[nodiscard]] ArmJoints gridJoints(double t_s) const;

  Side side_;
  ArmGeometry geometry_;
  RacketTimeline racket_;
  double t0_s_ = 0;
  std::vector<ArmJoints> grid_;
};

/// The ball cannon as static primitives (a stand, a body and a barrel along the launch direction
/// ending at the launch point).
std::vector<Primitive> cannonPrimitives(const CannonParams& cannon);

}  // namespace rallies::sim
