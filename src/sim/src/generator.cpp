#include "rallies/sim/generator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kTargetTolM = 0.01;

/// Uniform draws from the raw 64-bit stream (the same numbers on every standard library).
class Sampler {
 public:
  explicit Sampler(std::mt19937_64& rng) : rng_(rng) {}
  double uniform() { return double(rng_() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double in(const Range& r) { return uniform(r.min, r.max); }
  bool chance(double p) { return uniform() < p; }
  double sign() { return uniform() < 0.5 ? -1.0 : 1.0; }

 private:
  std::mt19937_64& rng_;
};

ShotSpin sampleSpin(Sampler& S, const SpinMix& mix, const Range& spin_rps,
                    const Range& backspin_rps, double flat_max_rps, SpinKind& kind) {
  const double total = mix.topspin + mix.backspin + mix.sidespin + mix.flat;
  const double u = S.uniform() * total;
  if (u < mix.topspin) {
    kind = SpinKind::Topspin;
  } else if (u < mix.topspin + mix.backspin) {
    kind = SpinKind::Backspin;
  } else if (u < mix.topspin + mix.backspin + mix.sidespin) {
    kind = SpinKind::Sidespin;
  } else {
    kind = SpinKind::Flat;
  }
  ShotSpin spin;
  switch (kind) {
    case SpinKind::Topspin:
      spin.topspin_radps = kTwoPi * S.in(spin_rps);
      break;
    case SpinKind::Backspin:
      spin.topspin_radps = -kTwoPi * S.in(backspin_rps);
      break;
    case SpinKind::Sidespin: {
      // Mostly about the vertical axis, tilted towards top- or backspin.
      const double w = kTwoPi * S.in(spin_rps);
      const double tilt = S.uniform(-0.6, 0.6);
      spin.sidespin_radps = S.sign() * w * std::cos(tilt);
      spin.topspin_radps = w * std::sin(tilt);
      break;
    }
    case SpinKind::Flat:
      spin.topspin_radps = kTwoPi * S.uniform(-flat_max_rps, flat_max_rps);
      break;
  }
  return spin;
}

/// When the receiver hits the ball (see ShotParams).
struct HitRule {
  bool enabled = false;
  bool need_bounce = true;  ///< hit only after a bounce on the receiver's half
  double side_sign = 1.0;   ///< sign of x on the receiver's half
  double plane_abs_x = kInf;
  double min_height_m = 0.0;  ///< above the table surface
  double max_wait_s = 1.0;
};

/// Follows the ball along the trajectory grid, recording contacts and samples into the rally.
class Recorder {
 public:
  Recorder(const physics::Propagator& prop, Rally& rally, double dt_s)
      : prop_(prop), rally_(rally), dt_s_(dt_s) {}

  void start(const physics::BallState& s, double t_s) {
    s_ = s;
    t_ = t_s;
    rally_.trajectory.start(s, t_s);
  }

  void hit(const physics::BallState& in, const physics::BallState& out) {
    rally_.contacts.push_back({physics::ContactType::Racket, t_, in, out, false});
    rally_.trajectory.contact(out, t_, physics::ContactType::Racket);
    s_ = out;
  }

  /// Advances until the rule says the ball is hit (returns the incoming state; time()) or until
  /// the ball reaches the floor, comes to rest or `t_limit_s` (returns nothing; the trajectory
  /// is closed).
  std::optional<physics::BallState> follow(const HitRule& rule, double t_limit_s) {
    const double surface = prop_.environment().table.surface_z_m;
    const auto hitNow = [&](const physics::BallState& s, double t, double t_bounce) {
      const double sx = rule.side_sign;
      if (sx * s.p_m.x() >= rule.plane_abs_x) return true;
      if (s.v_mps.z() < 0 && s.p_m.z() - surface <= rule.min_height_m) return true;
      return t - t_bounce >= rule.max_wait_s;
    };
    bool bounced = !rule.need_bounce;
    double t_bounce = t_;
    auto k = static_cast<long long>(std::floor(t_ / dt_s_ + 1e-9));
    std::vector<physics::ContactEvent> events;
    while (true) {
      if (rule.enabled && bounced && hitNow(s_, t_, t_bounce)) return s_;
      if (t_ >= t_limit_s) break;
      double t_next = double(k + 1) * dt_s_;
      ++k;
      if (t_next <= t_ + 1e-12) continue;
      const bool on_grid = t_next <= t_limit_s;
      if (!on_grid) t_next = t_limit_s;
      events.clear();
      const auto res = prop_.propagate(s_, t_, t_next, &events);
      bool stop = false;
      const bool bounced_before = bounced;
      for (const auto& ev : events) {
        rally_.contacts.push_back(ev);
        rally_.trajectory.contact(ev.after, ev.t_s, ev.type);
        if (ev.type == physics::ContactType::Table && rule.side_sign * ev.before.p_m.x() > 0 &&
            !bounced) {
          bounced = true;
          t_bounce = ev.t_s;
        }
        if (ev.type == physics::ContactType::Floor) {
          s_ = ev.after;
          t_ = ev.t_s;
          stop = true;
          break;
        }
      }
      if (!stop && res.stop == physics::Stop::Rest) {
        s_ = res.state;
        t_ = res.t_s;
        stop = true;
      }
      if (stop) break;
      if (rule.enabled && bounced_before && events.empty() && hitNow(res.state, t_next, t_bounce)) {
        // The hit lies inside this step: bisect on the hit condition.
        double lo = 0.0, hi = t_next - t_;
        for (int it = 0; it < 60 && hi - lo > 1e-10; ++it) {
          const double mid = 0.5 * (lo + hi);
          const auto sm = prop_.propagate(s_, t_, t_ + mid);
          if (hitNow(sm.state, t_ + mid, t_bounce)) {
            hi = mid;
          } else {
            lo = mid;
          }
        }
        s_ = prop_.propagate(s_, t_, t_ + hi).state;
        t_ += hi;
        return s_;
      }
      if (on_grid) rally_.trajectory.addSample(res.state, t_next);
      s_ = res.state;
      t_ = t_next;
    }
    rally_.trajectory.finish(t_);
    return std::nullopt;
  }

  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] const physics::BallState& state() const { return s_; }

 private:
  const physics::Propagator& prop_;
  Rally& rally_;
  double dt_s_;
  physics::BallState s_;
  double t_ = 0;
};

/// Why a shot solve failed, and how the next try changes the shot.
enum class Failure {
  Low,    ///< solved, but too close to the net: slower (a higher arc)
  Short,  ///< cannot reach the target: faster, less spin
  Other,  ///< no solution (e.g. too much lift): slower, less spin
};

void adjust(Failure f, const Range& speeds, double max_topspin_rps, double& speed_mps,
            ShotSpin& spin) {
  constexpr double kSlower = 0.88, kLessSpin = 0.75, kMoreSpin = 1.15;
  switch (f) {
    case Failure::Low:
      // A higher arc: slower and, for a topspin shot, more dip.
      speed_mps = std::max(speeds.min, speed_mps * kSlower);
      if (spin.topspin_radps > 0) {
        spin.topspin_radps = std::min(spin.topspin_radps * kMoreSpin,
                                      std::max(spin.topspin_radps, kTwoPi * max_topspin_rps));
      }
      break;
    case Failure::Short:
      speed_mps = std::min(speeds.max, speed_mps / kSlower);
      spin.topspin_radps *= kLessSpin;
      spin.sidespin_radps *= kLessSpin;
      break;
    case Failure::Other:
      speed_mps = std::max(speeds.min, speed_mps * kSlower);
      spin.topspin_radps *= kLessSpin;
      spin.sidespin_radps *= kLessSpin;
      break;
  }
}

/// Faster topspin shots carry more spin: the spin's place in its range becomes the mean of its
/// uniform draw and the speed's place in the speed range.
void correlateTopspin(const ShotParams& p, double speed_mps, ShotSpin& spin) {
  const Range& w = p.spin_rps;
  const Range& v = p.speed_mps;
  if (w.max <= w.min || v.max <= v.min) return;
  const double u = (spin.topspin_radps / kTwoPi - w.min) / (w.max - w.min);
  const double fv = std::clamp((speed_mps - v.min) / (v.max - v.min), 0.0, 1.0);
  spin.topspin_radps = kTwoPi * (w.min + (w.max - w.min) * (0.5 * u + 0.5 * fv));
}

/// What the hitter intends with a shot.
enum class Intent { Good, Net, Out };

struct Planned {
  physics::BallState out;
  Vec3 target_m = Vec3::Zero();
  Vec3 landing_m = Vec3::Zero();
  physics::ContactType landing = physics::ContactType::Table;
  double net_clearance_m = 0;
  double speed_mps = 0;
  SpinKind spin_kind = SpinKind::Flat;
  int tries = 0;
};

}  // namespace

std::mt19937_64 rallyRng(std::uint64_t seed, std::size_t index) {
  const auto idx = static_cast<std::uint64_t>(index);
  std::seed_seq seq{std::uint32_t(seed & 0xffffffffu), std::uint32_t(seed >> 32),
                    std::uint32_t(idx & 0xffffffffu), std::uint32_t(idx >> 32), 0x52a11e5u};
  return std::mt19937_64(seq);
}

void requireIttfTable(const physics::Environment& env, const std::string& source) {
  const TableGeometry ittf;
  const auto& t = env.table;
  std::string differing;
  const auto check = [&](const char* key, double value, double standard) {
    if (value == standard) return;
    differing += fmt::format("{}{} = {:g} m (ITTF: {:g} m)", differing.empty() ? "" : ", ", key,
                             value, standard);
  };
  check("table.length_m", t.length_m, ittf.length_m);
  check("table.width_m", t.width_m, ittf.width_m);
  check("net.height_m", t.net_height_m, ittf.net_height_m);
  check("net.overhang_m", t.net_overhang_m, ittf.net_overhang_m);
  if (!differing.empty())
    throw Error(fmt::format(
        "{}: {}: the simulated lab is built around the ITTF table (2.74 x 1.525 m, net 0.1525 m): "
        "leave the table's and net's sizes out of a physics file used to simulate",
        source, differing));
}

RallyGenerator::RallyGenerator(RallyPreset preset, physics::Environment env, std::uint64_t seed,
                               GeneratorOptions options)
    : preset_(std::move(preset)),
      env_(std::move(env)),
      seed_(seed),
      opt_(options),
      propagator_(env_),
      solver_(env_) {
  validate(preset_);
  // A physics file may change the ball's constants, not the table's size.
  requireIttfTable(env_, "generator");
  if (!(opt_.sample_dt_s > 0 && opt_.sample_dt_s <= 1e-3 + 1e-15)) {
    throw Error("generator: sample_dt_s must lie in (0, 1 ms]");
  }
  if (opt_.max_solver_tries < 1) throw Error("generator: max_solver_tries must be >= 1");
}

std::vector<Rally> RallyGenerator::generate(std::size_t first, std::size_t count) const {
  std::vector<Rally> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) out.push_back(generate(first + i));
  return out;
}

Rally RallyGenerator::generate(std::size_t index) const {
  auto rng = rallyRng(seed_, index);
  Sampler S(rng);
  const auto& table = env_.table;
  const double r = env_.flight.radius_m;
  const double half_l = table.halfLength();
  const double half_w = table.halfWidth();
  const double surface = table.surface_z_m;

  Rally rally;
  rally.index = index;
  rally.seed = seed_;
  rally.trajectory = BallTrajectory(env_.flight, opt_.sample_dt_s);
  Recorder rec(propagator_, rally, opt_.sample_dt_s);

  // Who starts: the cannon if there is one, else the serve changes every two rallies.
  Side server = (index / 2) % 2 == 0 ? Side::A : Side::B;
  if (preset_.player(Side::A) == PlayerKind::Cannon) server = Side::A;
  if (preset_.player(Side::B) == PlayerKind::Cannon) server = Side::B;
  rally.server = server;

  const auto recordHit = [&](Side hitter, ShotKind kind, const physics::BallState& in,
                             const Planned& plan) {
    Shot shot;
    shot.t_s = rec.time();
    shot.hitter = hitter;
    shot.kind = kind;
    shot.spin_kind = plan.spin_kind;
    shot.speed_mps = plan.out.v_mps.norm();
    shot.spin_radps = plan.out.w_radps;
    shot.spin_rps = plan.out.w_radps.norm() / kTwoPi;
    shot.hit_m = plan.out.p_m;
    shot.velocity_in_mps = in.v_mps;
    shot.velocity_out_mps = plan.out.v_mps;
    shot.target_m = plan.target_m;
    shot.landing_m = plan.landing_m;
    shot.landing = plan.landing;
    shot.net_clearance_m = plan.net_clearance_m;
    shot.solver_tries = plan.tries;
    if (kind != ShotKind::Cannon) {
      rec.hit(in, plan.out);
      RacketHit rh;
      rh.t_s = rec.time();
      rh.side = hitter;
      rh.shot = rally.shots.size();
      rh.racket = racketForHit(in, plan.out, env_.racket_contact.restitution, r);
      rally.rackets[indexOf(hitter)].push_back(rh);
    }
    rally.shots.push_back(shot);
  };

  // First contact of a launched ball on the real table, net and floor.
  const auto firstContact = [&](const physics::BallState& s, double t0) {
    return propagator_.untilContact(s, t0, t0 + 3.0, physics::kStaticContacts);
  };

  // --- The first shot: a serve or a cannon launch.
  if (preset_.player(server) == PlayerKind::Cannon) {
    const auto& c = preset_.cannon;
    physics::BallState s0;
    s0.p_m = c.position_m;
    s0.v_mps = (c.speed_mps + S.uniform(-c.speed_jitter_mps, c.speed_jitter_mps)) * c.direction;
    s0.w_radps = kTwoPi * c.spin_rps;
    rec.start(s0, 0.0);
    Planned plan;
    plan.out = s0;
    plan.spin_kind = c.spin_rps.norm() < 1e-9 ? SpinKind::Flat : SpinKind::Topspin;
    const Vec3 d_h(c.direction.x(), c.direction.y(), 0.0);
    if (d_h.norm() > 1e-9 && c.spin_rps.norm() > 1e-9) {
      const Vec3 top = Vec3::UnitZ().cross(d_h.normalized());
      const Vec3 w = c.spin_rps;
      const double t_c = w.dot(top), s_c = w.z();
      plan.spin_kind = std::abs(s_c) > std::abs(t_c)
                           ? SpinKind::Sidespin
                           : (t_c >= 0 ? SpinKind::Topspin : SpinKind::Backspin);
    }
    const auto fc = firstContact(s0, 0.0);
    plan.landing = fc.contact.type;
    plan.landing_m = fc.contact.before.p_m;
    plan.target_m = plan.landing_m;
    plan.net_clearance_m = solver_.netClearance(s0, 3.0);
    recordHit(server, ShotKind::Cannon, s0, plan);
  } else {
    const auto& sp = preset_.serve;
    const double ss = sideSign(server);
    std::optional<Planned> plan;
    std::optional<physics::BallState> in;
    const double y_max = half_w - sp.side_margin_m;
    constexpr int kTosses = 5;
    for (int toss_try = 0; toss_try < kTosses && !plan; ++toss_try) {
      // The toss: straight up from the hand, hit on the way down at the hand's height.
      physics::BallState toss;
      toss.p_m = Vec3(ss * (half_l + S.in(sp.behind_end_m)), S.in(sp.lateral_m),
                      surface + S.in(sp.height_m));
      toss.v_mps = Vec3(0, 0, std::sqrt(2.0 * env_.flight.gravity_mps2 * S.in(sp.toss_m)));
      rally.contacts.clear();
      rec.start(toss, 0.0);
      HitRule toss_rule;
      toss_rule.enabled = true;
      toss_rule.need_bounce = false;
      toss_rule.side_sign = ss;
      toss_rule.min_height_m = toss.p_m.z() - surface;
      toss_rule.max_wait_s = 5.0;
      in = rec.follow(toss_rule, 5.0);
      if (!in) throw Error("serve: the tossed ball was not hit");
      const double t_hit = rec.time();
      for (int attempt = 0; attempt < 2 * opt_.max_solver_tries && !plan; ++attempt) {
        SpinKind kind = SpinKind::Flat;
        ShotSpin spin;
        Vec2 target;
        double second_x = 0;
        if (attempt + 1 == 2 * opt_.max_solver_tries) {
          // Last resort: a flat serve through the middle of the ranges.
          target = Vec2(ss * (half_l - 0.5 * (sp.first_bounce_m.min + sp.first_bounce_m.max)),
                        0.5 * in->p_m.y());
          second_x = -ss * 0.5 * (sp.second_bounce_m.min + sp.second_bounce_m.max);
        } else {
          // Aim the first bounce on the line from the hit to a second-bounce point on the
          // receiver's half (sidespin bends the path a little).
          spin = sampleSpin(S, sp.spin_mix, sp.spin_rps, sp.spin_rps, sp.flat_spin_max_rps, kind);
          const double x1 = ss * (half_l - S.in(sp.first_bounce_m));
          second_x = -ss * S.in(sp.second_bounce_m);
          const double y2 = S.uniform(-y_max, y_max);
          const Vec3& h = in->p_m;
          target = Vec2(x1, h.y() + (y2 - h.y()) * (x1 - h.x()) / (second_x - h.x()));
        }
        const auto sol =
            solver_.solveServe(in->p_m, target, second_x, spin, sp.speed_mps.min, sp.speed_mps.max);
        if (!sol || sol->net_clearance_m < sp.net_clearance_m ||
            sol->shot.elevation_rad > sp.max_elevation_deg * kPi / 180.0) {
          continue;
        }
        // Check on the real table and net.
        const auto b1 = firstContact(sol->shot.launch, t_hit);
        if (b1.stop != physics::Stop::Contact || b1.contact.type != physics::ContactType::Table ||
            ss * b1.contact.before.p_m.x() <= 0 ||
            (b1.contact.before.p_m.head<2>() - target).norm() > kTargetTolM) {
          continue;
        }
        const auto b2 = firstContact(b1.state, b1.t_s);
        if (b2.stop != physics::Stop::Contact || b2.contact.type != physics::ContactType::Table ||
            ss * b2.contact.before.p_m.x() >= 0) {
          continue;
        }
        Planned p;
        p.out = sol->shot.launch;
        p.target_m = Vec3(target.x(), target.y(), surface + r);
        p.landing_m = b2.contact.before.p_m;
        p.landing = physics::ContactType::Table;
        p.net_clearance_m = sol->net_clearance_m;
        p.spin_kind = kind;
        p.tries = toss_try * 2 * opt_.max_solver_tries + attempt + 1;
        plan = p;
      }
    }
    if (!plan) {
      throw Error("serve: no legal serve found for preset '" + preset_.name +
                  "' (check the serve speed, height and bounce ranges)");
    }
    recordHit(server, ShotKind::Serve, *in, *plan);
  }

  // How the rally ends after a good shot, or nothing when the receiver returns it.
  const auto endAfterGoodShot = [&](Side receiver, bool missed) -> std::optional<RallyEnd> {
    if (preset_.player(receiver) == PlayerKind::Cannon || missed) return RallyEnd::Miss;
    if (int(rally.shots.size()) >= preset_.max_shots) return RallyEnd::MaxShots;
    return std::nullopt;
  };

  // The first shot's outcome.
  {
    Shot& first = rally.shots.back();
    const bool landed_in = first.landing == physics::ContactType::Table &&
                           sideSign(opponent(server)) * first.landing_m.x() > 0;
    if (!landed_in) {
      first.outcome = first.landing == physics::ContactType::Net ? Outcome::Net : Outcome::Out;
      rally.end = first.outcome == Outcome::Net ? RallyEnd::Net : RallyEnd::Out;
    } else {
      const auto e = endAfterGoodShot(opponent(server), S.chance(preset_.outcomes.miss));
      first.outcome = e ? Outcome::Missed : Outcome::Returned;
      if (e) rally.end = *e;
    }
  }

  Side hitter = server;
  const auto& shp = preset_.shots;
  const auto& oc = preset_.outcomes;
  while (rally.shots.back().outcome == Outcome::Returned) {
    const Side receiver = opponent(hitter);
    const double rs = sideSign(receiver);  // receiver's half
    HitRule rule;
    rule.enabled = true;
    rule.need_bounce = true;
    rule.side_sign = rs;
    rule.plane_abs_x = half_l + S.in(shp.behind_end_m);
    rule.min_height_m = S.in(shp.min_height_m);
    rule.max_wait_s = opt_.max_wait_s;
    const auto in = rec.follow(rule, rec.time() + opt_.follow_after_end_s);
    if (!in) {
      rally.shots.back().outcome = Outcome::Missed;
      rally.end = RallyEnd::Miss;
      return rally;
    }
    // The receiver hits: what it intends, and whether its good shot will be returned.
    const double u = S.uniform();
    Intent intent = Intent::Good;
    bool will_be_missed = false;
    if (u < oc.net) {
      intent = Intent::Net;
    } else if (u < oc.net + oc.out) {
      intent = Intent::Out;
    } else if (u < oc.net + oc.out + oc.miss) {
      will_be_missed = true;
    }
    const double os = -rs;  // the receiver's opponent's half (the new receiver)
    const double t_hit = rec.time();
    std::optional<Planned> plan;
    Vec3 target = Vec3::Zero();
    ShotSpin spin;
    SpinKind kind = SpinKind::Flat;
    double speed = 0;
    Failure failure = Failure::Other;
    Range speeds = shp.speed_mps;
    for (int attempt = 0; attempt < opt_.max_solver_tries && !plan; ++attempt) {
      const bool safe = attempt >= opt_.max_solver_tries - opt_.resample_every;
      if (attempt % opt_.resample_every == 0) {
        spin = sampleSpin(S, shp.spin_mix, shp.spin_rps, shp.backspin_rps, shp.flat_spin_max_rps,
                          kind);
        speeds = kind == SpinKind::Backspin ? shp.backspin_speed_mps : shp.speed_mps;
        speed = S.in(speeds);
        if (kind == SpinKind::Topspin) correlateTopspin(shp, speed, spin);
        if (safe) {
          // The last tries: a safe ball, slow with light topspin.
          kind = SpinKind::Topspin;
          speeds = shp.speed_mps;
          speed = speeds.min + 0.2 * (speeds.max - speeds.min);
          spin = ShotSpin{kTwoPi * shp.spin_rps.min, 0, 0};
        }
        switch (intent) {
          case Intent::Good: {
            const double y_max = half_w - shp.target.side_m;
            target = Vec3(os * S.uniform(shp.target.net_m, half_l - shp.target.end_m),
                          S.uniform(-y_max, y_max), surface + r);
            break;
          }
          case Intent::Net:
            target = Vec3(0.0, S.uniform(-0.6, 0.6) * half_w,
                          surface + S.uniform(0.03, table.net_height_m - 0.04));
            break;
          case Intent::Out:
            if (S.chance(0.5)) {  // long
              target = Vec3(os * (half_l + S.uniform(0.03, 0.3)), S.uniform(-0.9, 0.9) * half_w,
                            surface + r);
            } else {  // wide
              target = Vec3(os * S.uniform(0.3, half_l - 0.1),
                            S.sign() * (half_w + S.uniform(0.03, 0.25)), surface + r);
            }
            break;
        }
      } else {
        adjust(failure, speeds, kind == SpinKind::Topspin ? shp.spin_rps.max : 0.0, speed, spin);
      }
      const auto sol =
          intent == Intent::Net
              ? solver_.solveNetPoint(in->p_m, Vec2(target.y(), target.z()), speed, spin)
              : solver_.solveLanding(in->p_m, target.head<2>(), speed, spin);
      if (!sol) {
        const Vec2 aim = intent == Intent::Net ? Vec2(0.0, target.y()) : Vec2(target.head<2>());
        failure = solver_.reach(in->p_m, aim, speed, spin) < (aim - in->p_m.head<2>()).norm()
                      ? Failure::Short
                      : Failure::Other;
        continue;
      }
      failure = Failure::Other;
      if (sol->elevation_rad > shp.max_elevation_deg * kPi / 180.0) continue;
      if (intent != Intent::Net && sol->net_clearance_m < shp.net_clearance_m) {
        failure = Failure::Low;
        continue;
      }
      const auto fc = firstContact(sol->launch, t_hit);
      if (fc.stop != physics::Stop::Contact && fc.stop != physics::Stop::Rest) continue;
      const auto& c = fc.contact;
      bool ok = false;
      switch (intent) {
        case Intent::Good:
          ok = c.type == physics::ContactType::Table && os * c.before.p_m.x() > 0 &&
               (c.before.p_m.head<2>() - target.head<2>()).norm() <= kTargetTolM;
          break;
        case Intent::Net:
          ok = c.type == physics::ContactType::Net;
          break;
        case Intent::Out:
          ok = c.type == physics::ContactType::Floor && os * c.before.p_m.x() > 0;
          break;
      }
      if (!ok) continue;
      Planned p;
      p.out = sol->launch;
      p.target_m = target;
      p.landing_m = c.before.p_m;
      p.landing = c.type;
      p.net_clearance_m = sol->net_clearance_m;
      p.spin_kind = kind;
      p.tries = attempt + 1;
      plan = p;
    }
    if (!plan) {
      // No shot found: the receiver misses the ball.
      rally.shots.back().outcome = Outcome::Missed;
      rally.end = RallyEnd::Miss;
      rec.follow(HitRule{}, rec.time() + opt_.follow_after_end_s);
      return rally;
    }
    recordHit(receiver, ShotKind::Return, *in, *plan);
    hitter = receiver;
    Shot& shot = rally.shots.back();
    switch (intent) {
      case Intent::Net:
        shot.outcome = Outcome::Net;
        rally.end = RallyEnd::Net;
        break;
      case Intent::Out:
        shot.outcome = Outcome::Out;
        rally.end = RallyEnd::Out;
        break;
      case Intent::Good: {
        const auto e = endAfterGoodShot(opponent(receiver), will_be_missed);
        shot.outcome = e ? Outcome::Missed : Outcome::Returned;
        if (e) rally.end = *e;
        break;
      }
    }
  }
  // The last ball flies on until the floor, rest or the time limit.
  rec.follow(HitRule{}, rec.time() + opt_.follow_after_end_s);
  return rally;
}

}  // namespace rallies::sim
