#include "rallies/sim/preset.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"

namespace rallies::sim {

const char* toString(Side side) {
  return side == Side::A ? "A" : "B";
}

const char* toString(PlayerKind kind) {
  switch (kind) {
    case PlayerKind::Human:
      return "human";
    case PlayerKind::Robot:
      return "robot";
    case PlayerKind::Cannon:
      return "cannon";
  }
  return "unknown";
}

const char* toString(SpinKind kind) {
  switch (kind) {
    case SpinKind::Topspin:
      return "topspin";
    case SpinKind::Backspin:
      return "backspin";
    case SpinKind::Sidespin:
      return "sidespin";
    case SpinKind::Flat:
      return "flat";
  }
  return "unknown";
}

namespace {

using config::inRange;
using config::Node;

double readNumber(const Node& parent, const char* key, double fallback, double lo, double hi) {
  const auto n = parent.get(key);
  if (!n) return fallback;
  return inRange(*n, n->asDouble(), lo, hi);
}

Range readRange(const Node& parent, const char* key, Range fallback, double lo, double hi) {
  const auto n = parent.get(key);
  if (!n) return fallback;
  const auto v = n->asDoubles(2);
  inRange(n->at(0), v[0], lo, hi);
  inRange(n->at(1), v[1], lo, hi);
  if (v[0] > v[1]) n->fail("expected [min, max] with min <= max");
  return Range{v[0], v[1]};
}

SpinMix readSpinMix(const Node& parent, SpinMix mix) {
  const auto n = parent.get("spin_mix");
  if (!n) return mix;
  n->allowKeys({"topspin", "backspin", "sidespin", "flat"});
  // Listed weights replace the defaults; unlisted kinds get weight 0.
  mix.topspin = readNumber(*n, "topspin", 0.0, 0.0, 1000.0);
  mix.backspin = readNumber(*n, "backspin", 0.0, 0.0, 1000.0);
  mix.sidespin = readNumber(*n, "sidespin", 0.0, 0.0, 1000.0);
  mix.flat = readNumber(*n, "flat", 0.0, 0.0, 1000.0);
  if (!(mix.topspin + mix.backspin + mix.sidespin + mix.flat > 0)) {
    n->fail("at least one spin kind needs a positive weight");
  }
  return mix;
}

PlayerKind readPlayer(const Node& n) {
  const std::string s = n.asString();
  if (s == "human") return PlayerKind::Human;
  if (s == "robot") return PlayerKind::Robot;
  if (s == "cannon") return PlayerKind::Cannon;
  n.fail("unknown player kind '" + s + "' (expected human, robot or cannon)");
}

void readShots(const Node& n, ShotParams& p) {
  n.allowKeys({"speed_mps", "spin_rps", "backspin_speed_mps", "backspin_rps", "flat_spin_max_rps",
               "spin_mix", "target_margins_m", "behind_end_m", "min_height_m", "net_clearance_m",
               "max_elevation_deg"});
  p.speed_mps = readRange(n, "speed_mps", p.speed_mps, 0.5, 40.0);
  p.spin_rps = readRange(n, "spin_rps", p.spin_rps, 0.0, 200.0);
  p.backspin_speed_mps = readRange(n, "backspin_speed_mps", p.backspin_speed_mps, 0.5, 40.0);
  p.backspin_rps = readRange(n, "backspin_rps", p.backspin_rps, 0.0, 200.0);
  p.flat_spin_max_rps = readNumber(n, "flat_spin_max_rps", p.flat_spin_max_rps, 0.0, 200.0);
  p.spin_mix = readSpinMix(n, p.spin_mix);
  if (const auto m = n.get("target_margins_m")) {
    m->allowKeys({"end", "side", "net"});
    p.target.end_m = readNumber(*m, "end", p.target.end_m, 0.0, 0.6);
    p.target.side_m = readNumber(*m, "side", p.target.side_m, 0.0, 0.3);
    p.target.net_m = readNumber(*m, "net", p.target.net_m, 0.0, 0.6);
  }
  p.behind_end_m = readRange(n, "behind_end_m", p.behind_end_m, -0.5, 3.0);
  p.min_height_m = readRange(n, "min_height_m", p.min_height_m, 0.05, 1.5);
  p.net_clearance_m = readNumber(n, "net_clearance_m", p.net_clearance_m, 0.0, 0.5);
  p.max_elevation_deg = readNumber(n, "max_elevation_deg", p.max_elevation_deg, 5.0, 80.0);
}

void readServe(const Node& n, ServeParams& p) {
  n.allowKeys({"speed_mps", "spin_rps", "flat_spin_max_rps", "spin_mix", "behind_end_m", "height_m",
               "lateral_m", "toss_m", "first_bounce_m", "second_bounce_m", "side_margin_m",
               "net_clearance_m", "max_elevation_deg"});
  p.speed_mps = readRange(n, "speed_mps", p.speed_mps, 0.5, 30.0);
  p.spin_rps = readRange(n, "spin_rps", p.spin_rps, 0.0, 200.0);
  p.flat_spin_max_rps = readNumber(n, "flat_spin_max_rps", p.flat_spin_max_rps, 0.0, 200.0);
  p.spin_mix = readSpinMix(n, p.spin_mix);
  p.behind_end_m = readRange(n, "behind_end_m", p.behind_end_m, 0.0, 1.0);
  p.height_m = readRange(n, "height_m", p.height_m, 0.03, 1.0);
  p.lateral_m = readRange(n, "lateral_m", p.lateral_m, -1.5, 1.5);
  p.toss_m = readRange(n, "toss_m", p.toss_m, 0.16, 2.0);
  p.first_bounce_m = readRange(n, "first_bounce_m", p.first_bounce_m, 0.05, 1.3);
  p.second_bounce_m = readRange(n, "second_bounce_m", p.second_bounce_m, 0.05, 1.3);
  p.side_margin_m = readNumber(n, "side_margin_m", p.side_margin_m, 0.0, 0.6);
  p.net_clearance_m = readNumber(n, "net_clearance_m", p.net_clearance_m, 0.0, 0.5);
  p.max_elevation_deg = readNumber(n, "max_elevation_deg", p.max_elevation_deg, 5.0, 80.0);
}

void readCannon(const Node& n, CannonParams& c) {
  n.allowKeys({"position_m", "direction", "speed_mps", "speed_jitter_mps", "spin_rps"});
  if (const auto p = n.get("position_m")) {
    c.position_m = p->asVec3();
    for (int i = 0; i < 3; ++i) inRange(p->at(std::size_t(i)), c.position_m[i], -10.0, 10.0);
  }
  if (const auto d = n.get("direction")) {
    c.direction = d->asVec3();
    const double norm = c.direction.norm();
    if (!(norm > 1e-9) || !std::isfinite(norm))
      d->fail("expected a non-zero direction of finite length (it is normalised)");
  }
  c.direction.normalize();
  c.speed_mps = readNumber(n, "speed_mps", c.speed_mps, 0.5, 40.0);
  c.speed_jitter_mps = readNumber(n, "speed_jitter_mps", c.speed_jitter_mps, 0.0, 5.0);
  if (c.speed_jitter_mps >= c.speed_mps) {
    n["speed_jitter_mps"].fail("must be smaller than speed_mps");
  }
  if (const auto s = n.get("spin_rps")) {
    c.spin_rps = s->asVec3();
    for (int i = 0; i < 3; ++i) inRange(s->at(std::size_t(i)), c.spin_rps[i], -200.0, 200.0);
  }
}

void checkRange(const Range& r, const char* what) {
  if (!(std::isfinite(r.min) && std::isfinite(r.max) && r.min <= r.max)) {
    throw Error(std::string(what) + ": expected a range with min <= max");
  }
}

double mixTotal(const SpinMix& m) {
  return m.topspin + m.backspin + m.sidespin + m.flat;
}

}  // namespace

void validate(const RallyPreset& p) {
  if (p.players[0] == PlayerKind::Cannon && p.players[1] == PlayerKind::Cannon) {
    throw Error("players: at most one side can be a cannon");
  }
  if (p.max_shots < 1) throw Error("max_shots must be at least 1");
  checkRange(p.shots.speed_mps, "shots.speed_mps");
  checkRange(p.shots.spin_rps, "shots.spin_rps");
  checkRange(p.shots.backspin_speed_mps, "shots.backspin_speed_mps");
  checkRange(p.shots.backspin_rps, "shots.backspin_rps");
  checkRange(p.shots.behind_end_m, "shots.behind_end_m");
  checkRange(p.shots.min_height_m, "shots.min_height_m");
  checkRange(p.serve.speed_mps, "serve.speed_mps");
  checkRange(p.serve.spin_rps, "serve.spin_rps");
  checkRange(p.serve.behind_end_m, "serve.behind_end_m");
  checkRange(p.serve.height_m, "serve.height_m");
  checkRange(p.serve.lateral_m, "serve.lateral_m");
  checkRange(p.serve.toss_m, "serve.toss_m");
  checkRange(p.serve.first_bounce_m, "serve.first_bounce_m");
  checkRange(p.serve.second_bounce_m, "serve.second_bounce_m");
  if (!(p.shots.speed_mps.min > 0 && p.shots.backspin_speed_mps.min > 0)) {
    throw Error("shots.speed_mps and shots.backspin_speed_mps must be positive");
  }
  if (!(p.serve.speed_mps.min > 0)) throw Error("serve.speed_mps must be positive");
  if (!(p.shots.min_height_m.min > 0.03)) {
    throw Error("shots.min_height_m must stay above 0.03 m (the ball would bounce twice)");
  }
  if (!(p.serve.height_m.min > 0.025)) throw Error("serve.height_m must stay above the table");
  if (!(p.serve.toss_m.min >= 0.16)) {
    throw Error("serve.toss_m must be at least 0.16 m (ITTF rule)");
  }
  if (!(mixTotal(p.shots.spin_mix) > 0)) throw Error("shots.spin_mix has no positive weight");
  if (!(mixTotal(p.serve.spin_mix) > 0)) throw Error("serve.spin_mix has no positive weight");
  const TableGeometry table;
  const auto& t = p.shots.target;
  if (!(t.end_m + t.net_m < table.halfLength() - 0.05)) {
    throw Error("shots.target_margins_m: end + net leaves no room on the half");
  }
  if (!(2 * t.side_m < table.width_m - 0.1)) {
    throw Error("shots.target_margins_m: side leaves no room across the table");
  }
  if (!(2 * p.serve.side_margin_m < table.width_m - 0.1)) {
    throw Error("serve.side_margin_m leaves no room across the table");
  }
  if (!(p.serve.first_bounce_m.max < table.halfLength())) {
    throw Error("serve.first_bounce_m must stay on the server's half");
  }
  if (!(p.serve.second_bounce_m.max < table.halfLength())) {
    throw Error("serve.second_bounce_m must stay on the receiver's half");
  }
  const auto& o = p.outcomes;
  for (const double q : {o.miss, o.net, o.out}) {
    if (!(q >= 0 && q <= 1)) throw Error("outcomes: probabilities must lie in [0, 1]");
  }
  if (o.miss + o.net + o.out > 1.0 + 1e-12) {
    throw Error("outcomes: miss + net + out must not exceed 1");
  }
  if (p.hasCannon()) {
    if (!(std::abs(p.cannon.direction.norm() - 1.0) < 1e-9)) {
      throw Error("cannon.direction must be a unit vector (a preset file's is normalised)");
    }
    if (!(p.cannon.speed_mps > p.cannon.speed_jitter_mps && p.cannon.speed_jitter_mps >= 0)) {
      throw Error("cannon.speed_mps must exceed cannon.speed_jitter_mps >= 0");
    }
  }
}

RallyPreset parsePreset(const std::string& yaml_text, const std::string& source) {
  const Node root = Node::parse(yaml_text, source);
  root.allowKeys({"name", "description", "players", "show_players", "background_people",
                  "max_shots", "shots", "serve", "outcomes", "cannon"});
  RallyPreset p;
  // Unnamed: the file's name without its extension.
  p.name = root.string("name", std::filesystem::path(source).stem().string());
  p.description = root.string("description", "");
  if (const auto pl = root.get("players")) {
    pl->allowKeys({"a", "b"});
    if (const auto a = pl->get("a")) p.players[0] = readPlayer(*a);
    if (const auto b = pl->get("b")) p.players[1] = readPlayer(*b);
    if (p.players[0] == PlayerKind::Cannon && p.players[1] == PlayerKind::Cannon) {
      pl->fail("at most one side can be a cannon");
    }
  }
  p.show_players = root.boolean("show_players", true);
  if (const auto b = root.get("background_people")) {
    p.background_people = b->asInt();
    inRange(*b, p.background_people, 0, 2);
  }
  if (const auto m = root.get("max_shots")) {
    p.max_shots = m->asInt();
    inRange(*m, p.max_shots, 1, 500);
  }
  if (const auto s = root.get("shots")) readShots(*s, p.shots);
  if (const auto s = root.get("serve")) readServe(*s, p.serve);
  if (const auto o = root.get("outcomes")) {
    o->allowKeys({"miss", "net", "out"});
    p.outcomes.miss = readNumber(*o, "miss", p.outcomes.miss, 0.0, 1.0);
    p.outcomes.net = readNumber(*o, "net", p.outcomes.net, 0.0, 1.0);
    p.outcomes.out = readNumber(*o, "out", p.outcomes.out, 0.0, 1.0);
    if (p.outcomes.miss + p.outcomes.net + p.outcomes.out > 1.0 + 1e-12) {
      o->fail("miss + net + out must not exceed 1");
    }
  }
  if (const auto c = root.get("cannon")) readCannon(*c, p.cannon);
  try {
    validate(p);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return p;
}

RallyPreset loadPreset(const std::filesystem::path& file) {
  return parsePreset(config::readTextFile(file, "preset file"), file.string());
}

std::filesystem::path resolvePreset(const std::string& name_or_path,
                                    const std::filesystem::path& config_dir) {
  namespace fs = std::filesystem;
  const fs::path asPath(name_or_path);
  const std::string ext = asPath.extension().string();
  const bool looks_like_path =
      name_or_path.find('/') != std::string::npos || ext == ".yaml" || ext == ".yml";
  if (looks_like_path) {
    if (fs::is_directory(asPath))
      throw Error("preset file '" + name_or_path + "' is a folder, not a file");
    if (!fs::is_regular_file(asPath)) throw Error("preset file '" + name_or_path + "' not found");
    return asPath;
  }
  const fs::path dir = config_dir / "presets";
  const fs::path file = dir / (name_or_path + ".yaml");
  if (fs::is_regular_file(file)) return file;
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  std::ostringstream os;
  os << "unknown preset '" << name_or_path << "' (no " << file.string() << "; available: ";
  for (std::size_t i = 0; i < names.size(); ++i) os << (i ? ", " : "") << names[i];
  if (names.empty()) os << "none";
  os << ")";
  throw Error(os.str());
}

}  // namespace rallies::sim
