#pragma once
// The rally generator: plays rallies from a preset on the real flight and contact models.
//
// A rally starts with a serve (or a cannon launch when one side is a cannon). Each good shot
// bounces on the receiver's half; the receiver hits it on its way (see ShotParams), choosing a
// target, a speed and a spin, and the shot solver finds the launch direction. A shot that cannot
// be solved, or whose solution does not clear the net, is retried with a lower speed (or, when
// the ball cannot reach the target, a higher speed and less spin), then with a new target, speed
// and spin, and in the last tries as a safe ball (slow, light topspin); a hit that cannot be
// solved at all counts as a miss. The rally ends on a miss, a net, an out or at the shot limit;
// the ball is then followed until it reaches the floor or comes to rest.
//
// Rally k is generated from its own std::mt19937_64 seeded from (seed, k), so it does not depend
// on how many rallies are generated.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "rallies/physics/environment.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/rally.hpp"
#include "rallies/sim/shot_solver.hpp"

namespace rallies::sim {

struct GeneratorOptions {
  double sample_dt_s = 1e-3;        ///< trajectory grid
  double max_wait_s = 1.0;          ///< a receiver hits at the latest this long after the bounce
  double follow_after_end_s = 3.0;  ///< the last ball is followed at most this long
  int max_solver_tries = 12;        ///< shot solves per hit before giving up
  int resample_every = 4;           ///< new target, speed and spin after this many failures
};

/// The random stream of rally `index`.
std::mt19937_64 rallyRng(std::uint64_t seed, std::size_t index);

/// The simulated lab (its rendered table, the players' places, the presets' targets) is built
/// around the ITTF table: throws Error "SOURCE: ..." naming each of `env`'s table.length_m,
/// table.width_m, net.height_m and net.overhang_m that differs from it.
void requireIttfTable(const physics::Environment& env, const std::string& source);

class RallyGenerator {
 public:
  RallyGenerator(RallyPreset preset, physics::Environment env, std::uint64_t seed,
                 GeneratorOptions options = {});

  /// Rally number `index` (deterministic in (seed, index)).
  [[nodiscard]] Rally generate(std::size_t index) const;
  /// Rallies first, first + 1, ..., first + count - 1.
  [[nodiscard]] std::vector<Rally> generate(std::size_t first, std::size_t count) const;

  [[nodiscard]] const RallyPreset& preset() const { return preset_; }
  [[nodiscard]] const physics::Environment& environment() const { return env_; }
  [[nodiscard]] const ShotSolver& solver() const { return solver_; }

 private:
  RallyPreset preset_;
  physics::Environment env_;
  std::uint64_t seed_;
  GeneratorOptions opt_;
  physics::Propagator propagator_;
  ShotSolver solver_;
};

}  // namespace rallies::sim
