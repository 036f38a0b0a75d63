#pragma once
// Shooting method on the real flight model: the launch direction (azimuth, elevation) that sends a
// ball with a given speed and spin from the hit point to a target, found by damped Newton
// iterations with finite-difference Jacobians. Landings are located with
// physics::Propagator::untilContact on the table plane (extended beyond the table so that the
// residual is defined for every direction); the net clearance is measured at x = 0.
#include <optional>

#include "rallies/physics/propagator.hpp"

namespace rallies::sim {

/// Spin in the shot's frame, which turns with the launch azimuth: with d the horizontal launch
/// direction, w = topspin (e_z x d) + sidespin e_z + corkspin d. Topspin < 0 is backspin.
struct ShotSpin {
  double topspin_radps = 0;
  double sidespin_radps = 0;
  double corkspin_radps = 0;

  [[nodiscard]] Vec3 world(double azimuth_rad) const;
};

struct ShotSolution {
  physics::BallState launch;      ///< at the hit point, with the solved velocity and the spin
  double azimuth_rad = 0;         ///< of the launch velocity, from +x towards +y
  double elevation_rad = 0;       ///< above the horizontal
  Vec3 reached_m = Vec3::Zero();  ///< the point the solver reached (landing or net plane)
  double flight_time_s = 0;       ///< from the hit to reached_m
  double error_m = 0;             ///< distance from reached_m to the target
  int iterations = 0;
  /// Ball-surface gap above the net top where the centre crosses x = 0 before landing; -inf if
  /// the ball does not cross x = 0 before reaching the target.
  double net_clearance_m = 0;
};

struct ShotSolverOptions {
  int max_iterations = 15;
  double tolerance_m = 1e-4;  ///< residual at convergence
  double fd_step_rad = 1e-6;  ///< finite-difference step of the Jacobian
  double max_flight_s = 3.0;
  double max_step_rad = 0.25;  ///< Newton step limit
};

class ShotSolver {
 public:
  explicit ShotSolver(const physics::Environment& env, ShotSolverOptions options = {});

  /// Direction for a ball from `hit_m` with `speed_mps` and `spin` whose first contact with the
  /// table plane is at (target_x, target_y). Empty when Newton does not converge.
  [[nodiscard]] std::optional<ShotSolution> solveLanding(const Vec3& hit_m, const Vec2& target_xy,
                                                         double speed_mps,
                                                         const ShotSpin& spin) const;
  /// Direction for which the ball centre crosses the net plane x = 0 at (target_y, target_z)
  /// (a shot into the net).
  [[nodiscard]] std::optional<ShotSolution> solveNetPoint(const Vec3& hit_m, const Vec2& target_yz,
                                                          double speed_mps,
                                                          const ShotSpin& spin) const;

  /// A serve: the direction for which the first bounce is at `first_xy` and the speed, within
  /// `speed_range`, for which the second bounce (on the receiver's half) is at x = second_x. A
  /// secant iteration on the speed around solveLanding. The net is ignored here: check
  /// ServeSolution::net_clearance_m.
  struct ServeSolution {
    ShotSolution shot;               ///< launch and first bounce
    physics::BallState after_first;  ///< just after the first bounce
    double first_bounce_t_s = 0;     ///< from the hit
    Vec3 second_bounce_m = Vec3::Zero();
    double net_clearance_m = 0;  ///< after the first bounce, at x = 0
  };
  [[nodiscard]] std::optional<ServeSolution> solveServe(const Vec3& hit_m, const Vec2& first_xy,
                                                        double second_x, const ShotSpin& spin,
                                                        double speed_min_mps,
                                                        double speed_max_mps) const;

  /// First contact with the (edgeless) table plane in flight from `s`, or nothing within max_s:
  /// the ball centre there and the time taken.
  struct Landing {
    physics::BallState before;
    physics::BallState after;
    double dt_s = 0;
  };
  [[nodiscard]] std::optional<Landing> landOnPlane(const physics::BallState& s, double max_s) const;

  /// The ball where its centre first crosses the plane x = x_m in contact-free flight within
  /// `max_s`, and the time taken; empty if it does not.
  struct Crossing {
    physics::BallState state;
    double dt_s = 0;
  };
  [[nodiscard]] std::optional<Crossing> crossPlaneX(const physics::BallState& s, double x_m,
                                                    double max_s) const;
  /// Gap between the ball's surface and the net top at the x = 0 crossing (negative if the
  /// centre passes below the top plus a radius); -inf if it does not cross.
  [[nodiscard]] double netClearance(const physics::BallState& s, double max_s) const;

  /// Horizontal distance from the hit at which a ball launched towards `aim_xy` at 40 degrees
  /// lands on the table plane (about the longest reach at that speed and spin).
  [[nodiscard]] double reach(const Vec3& hit_m, const Vec2& aim_xy, double speed_mps,
                             const ShotSpin& spin) const;

  /// Launch state for a direction.
  [[nodiscard]] physics::BallState launchState(const Vec3& hit_m, double speed_mps,
                                               double azimuth_rad, double elevation_rad,
                                               const ShotSpin& spin) const;

  [[nodiscard]] const physics::Environment& environment() const { return env_; }

 private:
  template <typename Residual>
  std::optional<ShotSolution> newton(const Vec3& hit_m, double speed_mps, const ShotSpin& spin,
                                     double az0, double el0, const Residual& residual) const;

  physics::Environment env_;
  ShotSolverOptions opt_;
  physics::Propagator landing_;  ///< table plane only, extended to every (x, y)
};

}  // namespace rallies::sim
