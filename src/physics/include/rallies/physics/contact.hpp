#pragma once
// Impacts of the ball with a surface: Nakashima's rigid-ball friction model applied in the contact
// frame, for the table, the net, the floor and a moving racket.
#include "rallies/physics/ball.hpp"

namespace rallies::physics {

struct ContactParams {
  double restitution = 0.9;  ///< e: normal speed ratio out/in
  double friction = 0.2;     ///< mu: Coulomb friction coefficient
};

struct ReboundResult {
  BallState after;
  double alpha = 0;      ///< slip parameter used (<= 2/5)
  bool rolling = false;  ///< the contact point stopped slipping during the impact
};

/// Rebound on a surface with outward unit normal `n` moving with `surface_velocity_mps`:
/// slip v_s = v_t - r (w x n) (tangential, relative to the surface), alpha = mu (1 + e) |v_n| /
/// |v_s| clamped to 2/5 (rolling), v_t+ = v_t - alpha v_s, v_n+ = -e v_n, w+ = w + 3 alpha /
/// (2 r) n x v_s. The position is unchanged. Kinetic energy never increases.
ReboundResult rebound(const BallState& before, const Vec3& n, const Vec3& surface_velocity_mps,
                      const ContactParams& params, double radius_m);

/// A racket at the moment of a hit: a disc with a normal facing the ball.
struct RacketState {
  Vec3 centre_m = Vec3::Zero();
  Vec3 normal = Vec3::UnitX();       ///< unit, pointing towards the ball
  Vec3 velocity_mps = Vec3::Zero();  ///< velocity of the racket face
  double radius_m = 0.08;
};

/// Racket rebound: the same model in the racket frame, relative to the moving racket.
ReboundResult racketRebound(const BallState& before, const RacketState& racket,
                            const ContactParams& params, double radius_m);

/// The mirror law v+ = v + (1 + e) n n^T (v_r - v): the simplest racket model (no friction).
Vec3 mirrorLaw(const Vec3& v_mps, const Vec3& n, const Vec3& racket_velocity_mps, double e);

}  // namespace rallies::physics
