#pragma once
// Players as articulated bodies (head, torso, upper and lower arms, hands, legs) holding a racket,
// animated from a rally's racket timeline: between hits the racket returns to a ready pose, and
// around each hit it sweeps along the racket velocity so that it meets the ball at the contact
// time with the contact pose. The body follows the racket hand; the arm reaches it by two-link
// inverse kinematics. This is kinematics for rendering (events and frames), not biomechanics.
#include <cstdint>
#include <functional>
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
/// Quintic smoothstep of s clamped to [0, 1]: from 0 to 1 with zero slope and curvature at both
/// ends (the animators' blends).
double smoothStep5(double s);

/// Clothing and build drawn from `rng` (deterministic by seed).
PlayerLook randomPlayerLook(std::mt19937_64& rng);

/// A racket's path through a rally from its hits: around each hit the racket sweeps along its
/// velocity through the contact pose at the contact time (at most 70 ms and 0.45 m each side);
/// between hits it recovers to a ready pose (0.25 s) and prepares the next swing (0.25 s), with
/// quintic smoothstep blends; when two hits are so close that the two overlap, the preparation
/// starts from the recovering pose. Shared by people and the robot arm.
class RacketTimeline {
 public:
  struct Pose {
    Vec3 centre;
    Vec3 normal;
  };
  /// How the preparation for a hit takes over from the recovery after the previous one when the
  /// two overlap (hits less than about 0.6 s apart).
  enum class Handover : std::uint8_t {
    Blended,  ///< the preparation starts from the recovering pose: no jump
    /// The preparation starts from the ready pose once the recovery is over: the racket jumps
    /// (up to 0.1 m in 1 ms). The animation of recordings made before 2026-12-18.
    Legacy,
  };
  /// `hits` in any order; `ready(t)` is the pose between swings.
  RacketTimeline(std::vector<RacketHit> hits, std::function<Pose(double)> ready,
                 Handover handover = Handover::Blended);

  [[nodiscard]] Pose at(double t_s) const;
  /// Centre, normal and (central-difference) velocity at t; `radius_m` is the blade's.
  [[nodiscard]] physics::RacketState state(double t_s, double radius_m) const;
  [[nodiscard]] const std::vector<RacketHit>& hits() const { return hits_; }

 private:
  std::vector<RacketHit> hits_;
  std::function<Pose(double)> ready_;
  Handover handover_ = Handover::Blended;
};

class PlayerAnimator {
 public:
  /// `hits`: the player's racket at each of its hits (Rally::rackets[side]), in time order.
  PlayerAnimator(Side side, std::vector<RacketHit> hits, PlayerLook look,
                 RacketTimeline::Handover handover = RacketTimeline::Handover::Blended);

  /// The racket at time t (centre, normal towards the ball side, velocity).
  [[nodiscard]] physics::RacketState racketAt(double t_s) const;
  /// Appends the body and racket primitives at time t, tagged with `object`.
  void primitives(double t_s, int object, std::vector<Primitive>& out) const;

  [[nodiscard]] Side side() const { return side_; }
  [[nodiscard]] const PlayerLook& look() const { return look_; }

 private:
  using Pose = RacketTimeline::Pose;
  [[nodiscard]] Pose racketPose(double t_s) const { return racket_.at(t_s); }
  [[nodiscard]] Vec3 handOf(const Pose& racket) const;

  Side side_;
  PlayerLook look_;
  double facing_ = 1.0;  ///< +1: player A faces +x; -1: player B faces -x
  RacketTimeline racket_;
};

}  // namespace rallies::sim
