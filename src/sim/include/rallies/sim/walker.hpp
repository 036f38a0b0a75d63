#pragma once
// People moving in the background of the lab (a coach, players waiting their turn): each walks
// back and forth along a straight path on the floor inside the cage, away from the table, with a
// walking gait (legs and arms swinging in opposition, a small bob), slowing down, pausing and
// turning at the ends. Kinematics for rendering (events and frames), not biomechanics.
#include <cstdint>
#include <vector>

#include "rallies/sim/player.hpp"
#include "rallies/sim/scene.hpp"

namespace rallies::sim {

/// A walker's beat: from `a_m` to `b_m` (floor points; z is ignored) and back, peak speed
/// `speed_mps`, standing `pause_s` at each end; `phase_s` shifts the walker's clock.
struct WalkerPath {
  Vec3 a_m = Vec3::Zero();
  Vec3 b_m = Vec3(2, 0, 0);
  double speed_mps = 1.0;
  double pause_s = 1.0;
  double phase_s = 0.0;
};

class WalkerAnimator {
 public:
  /// Throws Error for a path shorter than 0.5 m, a speed outside (0, 3] m/s or a negative pause.
  WalkerAnimator(WalkerPath path, PlayerLook look);

  /// Where the walker stands at time t (a floor point between a and b; z = 0) and which way it
  /// faces (unit, horizontal).
  [[nodiscard]] Vec3 positionAt(double t_s) const;
  [[nodiscard]] Vec3 headingAt(double t_s) const;
  /// Speed along the path at time t, m/s (0 during the pauses).
  [[nodiscard]] double speedAt(double t_s) const;
  /// Appends the body's primitives at time t (floor at `floor_z_m`), tagged with `object`.
  void primitives(double t_s, int object, std::vector<Primitive>& out,
                  double floor_z_m = -0.76) const;

  [[nodiscard]] const WalkerPath& path() const { return path_; }
  [[nodiscard]] const PlayerLook& look() const { return look_; }

 private:
  struct State {
    double s_m;     ///< distance from a along the path
    double dist_m;  ///< distance walked since t = 0 (drives the gait)
    double speed;   ///< m/s
    double yaw;     ///< the direction faced, from a -> b about z (turning during the pauses)
  };
  [[nodiscard]] State stateAt(double t_s) const;
  [[nodiscard]] Vec3 positionOf(const State& st) const;
  [[nodiscard]] Vec3 headingOf(const State& st) const;

  WalkerPath path_;
  PlayerLook look_;
  double length_m_ = 0;
  double leg_s_ = 0;  ///< time to walk the path once
};

/// `count` (0 to 2) people in the background of a lab whose cage is `look`'s: one along each
/// side wall (y = +-(cage_half_y - 0.5) m), beats of 2 to 4 m within |x| <= 3.5 m, peak speed 0.8
/// to 1.4 m/s, pauses of 0.5 to 3 s, clothing as the players'. Deterministic by `seed`.
std::vector<WalkerAnimator> makeWalkers(int count, const LabLook& look, std::uint64_t seed);

}  // namespace rallies::sim
