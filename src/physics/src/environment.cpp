#include "rallies/physics/environment.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"

namespace rallies::physics {

namespace {

void readContact(const config::Node& n, ContactParams& c) {
  n.allowKeys({"restitution", "friction"});
  c.restitution = n.numberInRange("restitution", c.restitution, 0.0, 1.0);
  c.friction = n.numberInRange("friction", c.friction, 0.0, 5.0);
}

}  // namespace

Environment parseEnvironment(const std::string& yaml_text, const std::string& source) {
  const auto root = config::Node::parse(yaml_text, source);
  root.allowKeys({"flight", "table", "net", "floor", "racket"});
  Environment env;
  if (const auto f = root.get("flight")) {
    f->allowKeys({"gravity_mps2", "k_drag_per_m", "k_magnus", "spin_decay_per_s", "radius_m"});
    // Within the ranges validate() checks (closed bounds just inside its open ones), here with
    // the key's line.
    env.flight.gravity_mps2 = f->numberInRange("gravity_mps2", env.flight.gravity_mps2, 1e-3, 100);
    env.flight.k_drag_per_m = f->numberInRange("k_drag_per_m", env.flight.k_drag_per_m, 0, 0.999);
    env.flight.k_magnus = f->numberInRange("k_magnus", env.flight.k_magnus, -0.099, 0.099);
    env.flight.spin_decay_per_s =
        f->numberInRange("spin_decay_per_s", env.flight.spin_decay_per_s, 0, 1e3);
    env.flight.radius_m = f->numberInRange("radius_m", env.flight.radius_m, 1e-3, 0.099);
  }
  if (const auto t = root.get("table")) {
    t->allowKeys({"restitution", "friction", "length_m", "width_m"});
    env.table_contact.restitution =
        t->numberInRange("restitution", env.table_contact.restitution, 0.0, 1.0);
    env.table_contact.friction = t->numberInRange("friction", env.table_contact.friction, 0.0, 5.0);
    // Sizes of a table one can play on (the simulated lab takes the ITTF one only, 2.74 x
    // 1.525 m with a 0.1525 m net: sim::RallyGenerator).
    env.table.length_m = t->numberInRange("length_m", env.table.length_m, 1.0, 4.0);
    env.table.width_m = t->numberInRange("width_m", env.table.width_m, 0.5, 2.5);
  }
  if (const auto n = root.get("net")) {
    n->allowKeys({"face", "top", "height_m", "overhang_m"});
    if (const auto face = n->get("face")) readContact(*face, env.net_face);
    if (const auto top = n->get("top")) readContact(*top, env.net_top);
    env.table.net_height_m = n->numberInRange("height_m", env.table.net_height_m, 0.05, 0.3);
    env.table.net_overhang_m = n->numberInRange("overhang_m", env.table.net_overhang_m, 0.0, 0.3);
  }
  if (const auto f = root.get("floor")) readContact(*f, env.floor_contact);
  if (const auto r = root.get("racket")) readContact(*r, env.racket_contact);
  try {
    validate(env);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return env;
}

Environment loadEnvironment(const std::filesystem::path& file) {
  return parseEnvironment(config::readTextFile(file, "physics config"), file.string());
}

void validate(const Environment& env) {
  const auto& f = env.flight;
  if (!(f.gravity_mps2 > 0)) throw Error("flight.gravity_mps2 must be positive");
  if (!(f.k_drag_per_m >= 0 && f.k_drag_per_m < 1.0)) {
    throw Error("flight.k_drag_per_m must lie in [0, 1)");
  }
  if (!(std::abs(f.k_magnus) < 0.1)) throw Error("flight.k_magnus must lie in (-0.1, 0.1)");
  if (!(f.spin_decay_per_s >= 0)) throw Error("flight.spin_decay_per_s must be >= 0");
  if (!(f.radius_m > 0 && f.radius_m < 0.1)) throw Error("flight.radius_m must lie in (0, 0.1)");
  const auto check = [](const ContactParams& c, const char* what) {
    if (!(c.restitution >= 0 && c.restitution <= 1)) {
      throw Error(std::string(what) + ".restitution must lie in [0, 1]");
    }
    if (!(c.friction >= 0)) throw Error(std::string(what) + ".friction must be >= 0");
  };
  check(env.table_contact, "table");
  check(env.net_face, "net.face");
  check(env.net_top, "net.top");
  check(env.floor_contact, "floor");
  check(env.racket_contact, "racket");
  if (!(env.table.length_m > 0 && env.table.width_m > 0 && env.table.net_height_m > 0)) {
    throw Error("table dimensions must be positive");
  }
  if (!(env.table.net_overhang_m >= 0)) throw Error("net.overhang_m must be >= 0");
}

}  // namespace rallies::physics
