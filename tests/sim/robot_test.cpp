// The robot preset's machines: arm kinematics (known poses, inverse kinematics round trips,
// reach), the arm meeting the ball at the robot's hits, and the cannon not in the ball's way.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>

#include "rallies/core/error.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/generator.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/robot.hpp"

namespace rallies::sim {
namespace {

RallyPreset preset(const std::string& name) {
  return loadPreset(std::string(RALLIES_SOURCE_DIR) + "/configs/presets/" + name + ".yaml");
}

TEST(ArmKinematics, ZeroJointsGiveTheStraightPosture) {
  ArmGeometry g;
  g.base_m = Vec3(1, 2, 0);
  g.base_yaw_rad = 0;  // forward = +x
  const ArmPose p = forwardKinematics(g, ArmJoints{});
  EXPECT_LT((p.shoulder - Vec3(1, 2, g.shoulder_height_m)).norm(), 1e-12);
  EXPECT_LT((p.elbow - Vec3(1, 2, g.shoulder_height_m + g.upper_arm_m)).norm(), 1e-12);
  const Vec3 wrist(1 + g.forearm_m, 2, g.shoulder_height_m + g.upper_arm_m);
  EXPECT_LT((p.wrist - wrist).norm(), 1e-12);
  EXPECT_LT((p.racket - wrist - Vec3(g.flange_m + g.handle_m, 0, 0)).norm(), 1e-12);
  EXPECT_LT((p.tool - Mat3::Identity()).norm(), 1e-12);
  // Axis 1 turns everything about the base's vertical: a quarter turn sends the forearm to +y.
  ArmJoints q{};
  q[0] = kPi / 2;
  const ArmPose t = forwardKinematics(g, q);
  EXPECT_NEAR(t.wrist.x(), 1.0, 1e-12);
  EXPECT_NEAR(t.wrist.y(), 2.0 + g.forearm_m, 1e-12);
  // Link lengths hold in any posture.
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int i = 0; i < 50; ++i) {
    ArmJoints r;
    for (auto& x : r) x = u(rng);
    const ArmPose a = forwardKinematics(g, r);
    EXPECT_NEAR((a.elbow - a.shoulder).norm(), g.upper_arm_m, 1e-12);
    EXPECT_NEAR((a.wrist - a.elbow).norm(), g.forearm_m, 1e-12);
    EXPECT_NEAR((a.racket - a.wrist).norm(), g.flange_m + g.handle_m, 1e-12);
    EXPECT_NEAR((a.tool.transpose() * a.tool - Mat3::Identity()).norm(), 0.0, 1e-12);
  }
}

TEST(ArmKinematics, InverseKinematicsRecoversReachablePoses) {
  const ArmGeometry g;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  const ArmJoints seed{0.0, 0.35, 1.2, 0.0, 1.2, 0.0};
  int solved = 0;
  for (int i = 0; i < 100; ++i) {
    ArmJoints truth = seed;
    for (auto& x : truth) x += u(rng);
    const ArmPose target = forwardKinematics(g, truth);
    const ArmIkResult r = solveArmIk(g, target.racket, target.tool.col(2), seed);
    solved += r.position_error_m < 1e-5 && r.normal_error_rad < 1e-4;
    // Whatever it returns is what it reports.
    const ArmPose got = forwardKinematics(g, r.q);
    EXPECT_NEAR((got.racket - target.racket).norm(), r.position_error_m, 1e-12);
    for (std::size_t k = 0; k < 6; ++k) {
      EXPECT_GE(r.q[k], g.lower[k]);
      EXPECT_LE(r.q[k], g.upper[k]);
    }
  }
  EXPECT_GE(solved, 97);
  // Out of reach: the closest pose, with its error reported.
  const Vec3 far = g.base_m + Vec3(-3, 0, 0.4);
  const ArmIkResult r = solveArmIk(g, far, Vec3(-1, 0, 0), seed);
  const double reach = g.upper_arm_m + g.forearm_m + g.flange_m + g.handle_m;
  EXPECT_GT(r.position_error_m,
            (far - (g.base_m + Vec3(0, 0, g.shoulder_height_m))).norm() - reach - 1e-6);
  EXPECT_LT(r.position_error_m, 3.0 - reach + 0.3);
}

TEST(RobotPreset, TheArmMeetsTheBallAtTheRobotsHitsAndMovesSmoothly) {
  const RallyPreset robot = preset("robot");
  const RallyGenerator gen(robot, physics::Environment{}, 7);
  std::vector<double> errors;
  for (std::size_t k = 0; k < 12; ++k) {
    const Rally rally = gen.generate(k);
    const auto robots = makeRobots(rally, robot);
    ASSERT_EQ(robots.size(), 1u);
    EXPECT_EQ(robots[0].side(), Side::B);
    // Nobody stands at the robot's end; an operator stands by the cannon.
    const auto people = makePlayers(rally, 7, robot);
    ASSERT_EQ(people.size(), 1u);
    EXPECT_EQ(people[0].side(), Side::A);
    for (const auto& h : rally.rackets[indexOf(Side::B)]) {
      const ArmIkResult r = robots[0].jointsAt(h.t_s);
      errors.push_back(r.position_error_m);
      EXPECT_LT(r.normal_error_rad, 0.05);
    }
    // Drawn arm: every link moves less than 15 mm per ms (15 m/s).
    std::vector<Primitive> prev, cur;
    robots[0].primitives(rally.trajectory.startTime(), 3, prev);
    for (double t = rally.trajectory.startTime() + 1e-3; t < rally.trajectory.endTime();
         t += 1e-3) {
      cur.clear();
      robots[0].primitives(t, 3, cur);
      ASSERT_EQ(cur.size(), prev.size());
      for (std::size_t i = 0; i < cur.size(); ++i) {
        EXPECT_EQ(cur[i].object, 3);
        EXPECT_LT((cur[i].a - prev[i].a).norm(), 0.015) << "t " << t << " part " << i;
      }
      std::swap(prev, cur);
    }
  }
  EXPECT_THROW(RobotAnimator(Side::B, {}, 1.0, 0.5), Error);
  ASSERT_GE(errors.size(), 6u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 1e-3);  // median: the racket where the ball meets it
  EXPECT_LT(errors.back(), 0.02);
}

TEST(RobotPreset, TheCannonIsStaticAndLeavesTheBallFree) {
  const RallyPreset robot = preset("robot");
  const auto statics = presetStatics(robot);
  ASSERT_FALSE(statics.empty());
  for (const auto& p : statics) EXPECT_EQ(p.object, -1);
  // Rays from the launch point forwards along the launch direction hit none of it.
  Hit h;
  const Vec3 dir = robot.cannon.direction.normalized();
  for (const auto& p : statics) {
    EXPECT_FALSE(intersect(p, robot.cannon.position_m, dir, 10.0, h));
  }
  // The barrel points along the launch: a ray backwards from just in front of the muzzle hits it.
  bool barrel = false;
  for (const auto& p : statics) {
    barrel |= intersect(p, robot.cannon.position_m + 0.01 * dir, -dir, 1.0, h);
  }
  EXPECT_TRUE(barrel);
  // No cannon, nothing; elite has none, and shows people at both ends.
  EXPECT_TRUE(presetStatics(preset("elite")).empty());
  EXPECT_TRUE(makeRobots(RallyGenerator(preset("elite"), physics::Environment{}, 1).generate(0),
                         preset("elite"))
                  .empty());
}

}  // namespace
}  // namespace rallies::sim
