// Player animation: the racket meets the ball at every hit, and the body moves like a body: no
// racket jumps between render steps and the trunk moves much slower than the racket in a swing.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "rallies/physics/environment.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/sim/player.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::sim {
namespace {

// Largest distance any point of the primitives list moves between two poses (capsule ends,
// centres; lists of the same layout).
double largestMove(const std::vector<Primitive>& a, const std::vector<Primitive>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    m = std::max(m, (a[i].a - b[i].a).norm());
    if (a[i].kind == Primitive::Kind::Capsule) m = std::max(m, (a[i].b - b[i].b).norm());
  }
  return m;
}

TEST(PlayerMotion, RacketMeetsTheBallAndTheBodyMovesSmoothly) {
  const RallyGenerator gen(
      loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/elite.yaml"),
      physics::Environment{}, 5);
  int rallies_with_hits = 0;
  for (std::size_t r = 0; r < 4; ++r) {
    const Rally rally = gen.generate(r);
    const auto players = makePlayers(rally, 5);
    ASSERT_EQ(players.size(), 2u);
    for (const auto& p : players) {
      const auto& hits = rally.rackets[indexOf(p.side())];
      rallies_with_hits += !hits.empty();
      for (const auto& h : hits) {
        EXPECT_LT((p.racketAt(h.t_s).centre_m - h.racket.centre_m).norm(), 1e-6);
      }
      // Per 1 ms step: the racket may sweep fast, the body (head, trunk) may not.
      double worst_racket = 0, worst_trunk = 0;
      std::vector<Primitive> prev, cur;
      p.primitives(rally.trajectory.startTime(), 1, prev);
      for (double t = rally.trajectory.startTime() + 1e-3; t < rally.trajectory.endTime();
           t += 1e-3) {
        cur.clear();
        p.primitives(t, 1, cur);
        ASSERT_EQ(cur.size(), prev.size());
        // The last two primitives are the racket's blade and handle.
        worst_racket = std::max(
            worst_racket, largestMove({prev.end() - 2, prev.end()}, {cur.end() - 2, cur.end()}));
        // Primitives 0 and 1 are the head and the trunk.
        worst_trunk = std::max(worst_trunk, largestMove({prev[0], prev[1]}, {cur[0], cur[1]}));
        std::swap(prev, cur);
      }
      // 1 ms steps: 40 mm per step is 40 m/s (no racket is faster); the trunk and head stay
      // below 9 m/s (a fast lunge; rare, most steps are far slower). (The elbow is not checked: the
      // two-link arm's elbow can swing fast about the shoulder-hand axis when the hand passes close
      // under the shoulder.)
      EXPECT_LT(worst_racket, 0.040) << "rally " << r;
      EXPECT_LT(worst_trunk, 0.009) << "rally " << r;
    }
  }
  EXPECT_GT(rallies_with_hits, 2);
}

}  // namespace
}  // namespace rallies::sim
