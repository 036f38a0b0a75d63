#include <gtest/gtest.h>

#include <string>

#include "rallies/core/error.hpp"
#include "rallies/sim/preset.hpp"

namespace rallies::sim {
namespace {

const std::string kConfigDir = std::string(RALLIES_SOURCE_DIR) + "/configs";

std::string errorOf(const std::string& yaml) {
  try {
    parsePreset(yaml, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Preset, BundledPresetsLoad) {
  for (const char* name : {"elite", "amateur", "robot", "launcher"}) {
    const RallyPreset p = loadPreset(resolvePreset(name, kConfigDir));
    EXPECT_EQ(p.name, name);
    EXPECT_NO_THROW(validate(p));
  }
  const RallyPreset robot = loadPreset(resolvePreset("robot", kConfigDir));
  EXPECT_EQ(robot.player(Side::A), PlayerKind::Cannon);
  EXPECT_EQ(robot.player(Side::B), PlayerKind::Robot);
  EXPECT_NEAR(robot.cannon.direction.norm(), 1.0, 1e-12);
  EXPECT_NEAR(robot.cannon.speed_mps, 6.5, 1e-12);
  const RallyPreset elite = loadPreset(resolvePreset("elite", kConfigDir));
  EXPECT_NEAR(elite.shots.speed_mps.max, 26.0, 1e-12);
  EXPECT_EQ(elite.players[0], PlayerKind::Human);
  EXPECT_TRUE(elite.show_players);
  const RallyPreset launcher = loadPreset(resolvePreset("launcher", kConfigDir));
  EXPECT_FALSE(launcher.show_players);
  EXPECT_EQ(launcher.max_shots, 1);
}

TEST(Preset, ParsesValues) {
  const RallyPreset p = parsePreset(
      "name: x\nplayers: {a: robot, b: human}\nmax_shots: 7\n"
      "shots:\n  speed_mps: [10, 12]\n  spin_mix: {topspin: 1}\n"
      "outcomes: {miss: 0.2, net: 0.1, out: 0.05}\n",
      "x.yaml");
  EXPECT_EQ(p.players[0], PlayerKind::Robot);
  EXPECT_EQ(p.max_shots, 7);
  // Without a name, the file's.
  EXPECT_EQ(parsePreset("max_shots: 3\n", "presets/my_drill.yaml").name, "my_drill");
  EXPECT_DOUBLE_EQ(p.shots.speed_mps.min, 10);
  EXPECT_DOUBLE_EQ(p.shots.spin_mix.backspin, 0);  // unlisted kinds get no weight
  EXPECT_DOUBLE_EQ(p.outcomes.net, 0.1);
}

TEST(Preset, UnknownKeyNamesFileLineAndKey) {
  const std::string e = errorOf("name: x\nshots:\n  speed: [1, 2]\n");
  EXPECT_NE(e.find("test.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("shots.speed"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("speed_mps"), std::string::npos) << e;  // lists the allowed keys
  const std::string top = errorOf("nmae: x\n");
  EXPECT_NE(top.find("test.yaml:1"), std::string::npos) << top;
  EXPECT_NE(top.find("nmae"), std::string::npos) << top;
}

TEST(Preset, OutOfRangeNamesFileLineAndKey) {
  const std::string e = errorOf("name: x\noutcomes:\n  miss: 1.5\n");
  EXPECT_NE(e.find("test.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("outcomes.miss"), std::string::npos) << e;
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;

  const std::string speed = errorOf("shots:\n  speed_mps: [5, 90]\n");
  EXPECT_NE(speed.find("test.yaml:2"), std::string::npos) << speed;
  EXPECT_NE(speed.find("shots.speed_mps[1]"), std::string::npos) << speed;

  const std::string order = errorOf("shots:\n  speed_mps: [20, 10]\n");
  EXPECT_NE(order.find("shots.speed_mps"), std::string::npos) << order;
  EXPECT_NE(order.find("min <= max"), std::string::npos) << order;

  const std::string sum = errorOf("outcomes: {miss: 0.6, net: 0.3, out: 0.3}\n");
  EXPECT_NE(sum.find("must not exceed 1"), std::string::npos) << sum;

  const std::string kind = errorOf("players: {a: alien}\n");
  EXPECT_NE(kind.find("players.a"), std::string::npos) << kind;
  EXPECT_NE(kind.find("human, robot or cannon"), std::string::npos) << kind;

  const std::string two = errorOf("players: {a: cannon, b: cannon}\n");
  EXPECT_NE(two.find("at most one"), std::string::npos) << two;

  const std::string toss = errorOf("serve:\n  toss_m: [0.05, 0.3]\n");
  EXPECT_NE(toss.find("serve.toss_m[0]"), std::string::npos) << toss;
}

TEST(Preset, MissingFile) {
  try {
    loadPreset("/nonexistent/dir/nothing.yaml");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cannot read preset file"), std::string::npos) << m;
    EXPECT_NE(m.find("/nonexistent/dir/nothing.yaml"), std::string::npos) << m;
  }
  try {
    resolvePreset("pro", kConfigDir);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("unknown preset 'pro'"), std::string::npos) << m;
    EXPECT_NE(m.find("elite"), std::string::npos) << m;  // lists what exists
  }
  EXPECT_THROW(resolvePreset("/nonexistent/x.yaml", kConfigDir), Error);
  EXPECT_EQ(resolvePreset(kConfigDir + "/presets/elite.yaml", kConfigDir),
            std::filesystem::path(kConfigDir + "/presets/elite.yaml"));
}

TEST(Preset, ValidateCatchesProgrammaticMistakes) {
  RallyPreset p;
  EXPECT_NO_THROW(validate(p));
  p.outcomes.miss = 0.9;
  p.outcomes.net = 0.2;
  EXPECT_THROW(validate(p), Error);
  p = RallyPreset{};
  p.shots.speed_mps = Range{10, 5};
  EXPECT_THROW(validate(p), Error);
  p = RallyPreset{};
  p.players = {PlayerKind::Cannon, PlayerKind::Cannon};
  EXPECT_THROW(validate(p), Error);
}

}  // namespace
}  // namespace rallies::sim
