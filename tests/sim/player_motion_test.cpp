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

TEST(RacketTimeline, TheNextPreparationTakesOverFromTheRecoveryWithoutAJump) {
  // Two hits 0.45 s apart: the recovery after the first (70 ms of swing, then 0.25 s) and the
  // preparation for the second (0.25 s, then 70 ms) overlap by about 0.2 s.
  const auto hit = [](double t, const Vec3& c, const Vec3& v) {
    RacketHit h;
    h.t_s = t;
    h.racket.centre_m = c;
    h.racket.velocity_mps = v;
    h.racket.normal = Vec3(1, 0, 0);
    return h;
  };
  const std::vector<RacketHit> close{hit(1.0, Vec3(-1.5, 0.6, 0.3), Vec3(6, 0, 2)),
                                     hit(1.45, Vec3(-1.5, -0.6, 0.2), Vec3(6, 0, 2))};
  const auto ready = [](double) {
    return RacketTimeline::Pose{Vec3(-1.85, 0.0, 0.25), Vec3(1, 0, 0)};
  };
  const RacketTimeline blended(close, ready);
  const RacketTimeline legacy(close, ready, RacketTimeline::Handover::Legacy);
  double worst_blended = 0, worst_legacy = 0;
  for (double t = 0.5; t < 2.0; t += 1e-3) {
    worst_blended =
        std::max(worst_blended, (blended.at(t + 1e-3).centre - blended.at(t).centre).norm());
    worst_legacy =
        std::max(worst_legacy, (legacy.at(t + 1e-3).centre - legacy.at(t).centre).norm());
  }
  // Quintic blends over 0.25 s between poses about 1.3 m apart peak near 10 mm per ms.
  EXPECT_LT(worst_blended, 0.015);
  EXPECT_GT(worst_legacy, 0.05);  // the former animation: a jump of several centimetres
  // Both meet the ball at the hits and agree wherever the two phases do not overlap.
  for (const auto& h : close) {
    EXPECT_LT((blended.at(h.t_s).centre - h.racket.centre_m).norm(), 1e-12);
    EXPECT_LT((legacy.at(h.t_s).centre - h.racket.centre_m).norm(), 1e-12);
  }
  const std::vector<RacketHit> apart{close[0], hit(2.5, Vec3(-1.5, -0.6, 0.2), Vec3(6, 0, 2))};
  const RacketTimeline blended_apart(apart, ready);
  const RacketTimeline legacy_apart(apart, ready, RacketTimeline::Handover::Legacy);
  for (double t = 0.5; t < 3.0; t += 1e-3) {
    EXPECT_EQ(blended_apart.at(t).centre, legacy_apart.at(t).centre) << t;
  }
}

}  // namespace
}  // namespace rallies::sim
