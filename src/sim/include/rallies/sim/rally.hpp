#pragma once
// A generated rally as plain data: the shots, every contact, the rackets at the hits and the ball
// trajectory.
//
// At a hit the ball's outgoing state (velocity and spin) comes from the shot model: the shot
// solver picks the launch velocity that sends the ball to its target with the sampled speed and
// spin. The racket pose is derived from it for animation, not the other way round: the racket
// normal is the mirror-law direction n = (v_out - v_in) / |v_out - v_in|, its centre lies one
// ball radius behind the ball along -n, the normal component of its velocity follows the mirror
// law, n . v_r = n . (v_out - v_in) / (1 + e) + n . v_in (e: the racket restitution), and its
// tangential velocity is the one for which the contact point rolls on the racket,
// v_r,t = (v_out - r w_out x n)_t.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "rallies/physics/contact.hpp"
#include "rallies/physics/propagator.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/trajectory.hpp"

namespace rallies::sim {

enum class ShotKind : std::uint8_t { Serve, Return, Cannon };
const char* toString(ShotKind kind);

enum class Outcome : std::uint8_t {
  Returned,  ///< landed on the receiver's half and was hit back
  Missed,    ///< landed on the receiver's half and was not returned: the ball flies to the floor
  Net,       ///< went into the net
  Out,       ///< crossed the net and landed beyond the table
};
const char* toString(Outcome outcome);

/// Why a rally ended.
enum class RallyEnd : std::uint8_t {
  Miss,      ///< a good shot was not returned
  Net,       ///< a shot into the net
  Out,       ///< a shot beyond the table
  MaxShots,  ///< the preset's shot limit: the last shot was not returned
};
const char* toString(RallyEnd end);

struct Shot {
  double t_s = 0;  ///< hit (or launch) time
  Side hitter = Side::A;
  ShotKind kind = ShotKind::Return;
  SpinKind spin_kind = SpinKind::Flat;
  Outcome outcome = Outcome::Returned;
  double speed_mps = 0;                  ///< launch speed
  Vec3 spin_radps = Vec3::Zero();        ///< launch spin, world frame
  double spin_rps = 0;                   ///< |spin| / 2 pi
  Vec3 hit_m = Vec3::Zero();             ///< ball centre at the hit
  Vec3 velocity_in_mps = Vec3::Zero();   ///< incoming velocity (serve: the falling toss)
  Vec3 velocity_out_mps = Vec3::Zero();  ///< launch velocity
  /// Aim of the solver: the first bounce (serve: on the server's half), for a net shot the point
  /// where the ball centre meets the net plane x = 0, for an out shot the point where it crosses
  /// the table plane beyond the table.
  Vec3 target_m = Vec3::Zero();
  /// Where the ball first met something past the net (receiver's half, floor) or the net.
  Vec3 landing_m = Vec3::Zero();
  physics::ContactType landing = physics::ContactType::Table;
  double net_clearance_m = 0;  ///< gap between ball and net top at x = 0 (negative: net shot)
  int solver_tries = 0;        ///< shot solves tried (speed lowered or resampled after a failure)
};

/// The racket of one player at one hit.
struct RacketHit {
  double t_s = 0;
  Side side = Side::A;
  std::size_t shot = 0;  ///< index into Rally::shots
  physics::RacketState racket;
};

struct Rally {
  std::size_t index = 0;
  std::uint64_t seed = 0;  ///< the generator's seed (the rally's own stream mixes in the index)
  Side server = Side::A;
  RallyEnd end = RallyEnd::Miss;
  std::vector<Shot> shots;
  /// Every contact in time order, racket hits included (type Racket, before/after the hit).
  std::vector<physics::ContactEvent> contacts;
  std::array<std::vector<RacketHit>, 2> rackets;  ///< per side [A, B]
  BallTrajectory trajectory;

  [[nodiscard]] double duration_s() const {
    return trajectory.empty() ? 0.0 : trajectory.endTime() - trajectory.startTime();
  }
};

struct RallySummary {
  std::size_t rallies = 0;
  std::size_t shots = 0;
  double duration_s = 0;  ///< sum of rally durations
  double max_speed_mps = 0;
  double max_spin_rps = 0;
  double mean_shots = 0;                  ///< per rally
  std::array<std::size_t, 4> outcomes{};  ///< counts indexed by Outcome
  std::array<std::size_t, 4> ends{};      ///< counts indexed by RallyEnd
};
RallySummary summarize(const std::vector<Rally>& rallies);

/// A rally without players or shots: the ball, in state `s0` at t = 0, flies for `duration_s`
/// through the contacts that `options` enables (table, net and floor by default), each one kept
/// in `contacts` and starting a segment of the trajectory, so that the trajectory's state at any
/// time is the propagator's. Grid samples every 1 ms and at the end; a ball that comes to rest
/// ends the trajectory there. Throws Error unless duration_s > 0.
Rally ballFlight(const physics::BallState& s0, double duration_s,
                 const physics::Environment& env = {},
                 const physics::PropagatorOptions& options = {});

/// The racket that would produce the hit from `in` to `out` (see the file comment).
physics::RacketState racketForHit(const physics::BallState& in, const physics::BallState& out,
                                  double racket_restitution, double ball_radius_m);

}  // namespace rallies::sim
