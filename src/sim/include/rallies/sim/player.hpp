#pragma once
// Players as articulated bodies (head, torso, upper and lower arms, hands, legs) holding a racket,
// animated from a rally's racket timeline: between hits the racket returns to a ready pose, and
// around each hit it sweeps along the racket velocity so that it meets the ball at the contact
// time with the contact pose. The body follows the racket hand; the arm reaches it by two-link
// inverse kinematics. This is kinematics for rendering (events and frames), not biomechanics.
#include <random>
#include <vector>

#include "rallies/sim/rally.hpp"
#include "rallies/sim/scene.hpp"

namespace rallies::sim {

struct PlayerLook {
  Vec3 shirt_rgb{0.8, 0.1, 0.1};
  Vec3 shorts_rgb{0.1, 0.1, 0.1};
  Vec3 skin_rgb{0.85, 0.65, 0.5};
  Vec3 shoe_rgb{0.9, 0.9, 0.9};
  Vec3 racket_rgb{0.6, 0.05, 0.05};
  double height_m = 1.75;
  bool right_handed = true;
};
/// Clothing and build drawn from `rng` (deterministic by seed).
PlayerLook randomPlayerLook(std::mt19937_64& rng);

class PlayerAnimator {
 public:
  /// `hits`: the player's racket at each of its hits (Rally::rackets[side]), in time order.
  PlayerAnimator(Side side, std::vector<RacketHit> hits, PlayerLook look);

  /// The racket at time t (centre, normal towards the ball side, velocity).
  [[nodiscard]] physics::RacketState racketAt(double t_s) const;
  /// Appends the body and racket primitives at time t, tagged with `object`.
  void primitives(double t_s, int object, std::vector<Primitive>& out) const;

  [[nodiscard]] Side side() const { return side_; }
  [[nodiscard]] const PlayerLook& look() const { return look_; }

 private:
  struct Pose {
    Vec3 centre;
    Vec3 normal;
  };
  [[nodiscard]] Pose racketPose(double t_s) const;
  [[nodiscard]] Pose readyPose(double t_s) const;
  [[nodiscard]] Vec3 handOf(const Pose& racket) const;

  Side side_;
  std::vector<RacketHit> hits_;
  PlayerLook look_;
  double facing_ = 1.0;  ///< +1: player A faces +x; -1: player B faces -x
};

}  // namespace rallies::sim
