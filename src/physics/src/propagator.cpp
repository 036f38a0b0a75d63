#include "rallies/physics/propagator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rallies/physics/root.hpp"

namespace rallies::physics {

const char* toString(ContactType type) {
  switch (type) {
    case ContactType::Table:
      return "table";
    case ContactType::Net:
      return "net";
    case ContactType::Floor:
      return "floor";
    case ContactType::Racket:
      return "racket";
  }
  return "unknown";
}

Propagator::Propagator(Environment env, PropagatorOptions options)
    : env_(std::move(env)), opt_(options) {
  validate(env_);
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Closest point of the net (a vertical segment in the x-z plane at x = 0) to the ball centre,
/// and whether it is the top edge.
struct NetPoint {
  double x = 0, z = 0;
  bool top = false;
};
NetPoint closestNetPoint(const TableGeometry& t, const Vec3& p) {
  const double z0 = t.surface_z_m;
  const double z1 = t.surface_z_m + t.net_height_m;
  NetPoint q;
  q.z = std::clamp(p.z(), z0, z1);
  q.top = p.z() >= z1;
  return q;
}

/// Signed clearance between the ball's surface and an obstacle; contact where it crosses zero.
double guard(ContactType type, const Environment& env, const BallState& s) {
  const double r = env.flight.radius_m;
  const auto& t = env.table;
  switch (type) {
    case ContactType::Table:
      return s.p_m.z() - r - t.surface_z_m;
    case ContactType::Net: {
      if (std::abs(s.p_m.y()) > t.netHalfWidth()) return kInf;
      const NetPoint q = closestNetPoint(t, s.p_m);
      return std::hypot(s.p_m.x() - q.x, s.p_m.z() - q.z) - r;
    }
    case ContactType::Floor:
      return s.p_m.z() - r - t.floor_z_m;
    case ContactType::Racket:
      return kInf;
  }
  return kInf;
}

/// Whether a guard crossing is a real contact (over the table, approaching the obstacle).
bool isContact(ContactType type, const Environment& env, const BallState& s) {
  switch (type) {
    case ContactType::Table:
      return env.table.over(s.p_m.x(), s.p_m.y()) && s.v_mps.z() < 0;
    case ContactType::Net: {
      const NetPoint q = closestNetPoint(env.table, s.p_m);
      const Vec3 n(s.p_m.x() - q.x, 0.0, s.p_m.z() - q.z);
      return n.dot(s.v_mps) < 0;
    }
    case ContactType::Floor:
      return s.v_mps.z() < 0;
    case ContactType::Racket:
      return false;
  }
  return false;
}

ReboundResult applyContact(ContactType type, const Environment& env, const BallState& s) {
  const double r = env.flight.radius_m;
  switch (type) {
    case ContactType::Table:
      return rebound(s, Vec3::UnitZ(), Vec3::Zero(), env.table_contact, r);
    case ContactType::Net: {
      const NetPoint q = closestNetPoint(env.table, s.p_m);
      Vec3 n(s.p_m.x() - q.x, 0.0, s.p_m.z() - q.z);
      if (n.norm() < 1e-12) n = Vec3(s.v_mps.x() > 0 ? -1.0 : 1.0, 0.0, 0.0);
      n.normalize();
      return rebound(s, n, Vec3::Zero(), q.top ? env.net_top : env.net_face, r);
    }
    case ContactType::Floor:
      return rebound(s, Vec3::UnitZ(), Vec3::Zero(), env.floor_contact, r);
    case ContactType::Racket:
      break;
  }
  return ReboundResult{s, 0.0, false};
}

/// Normal of the obstacle at the contact, for the rest test.
double normalSpeed(ContactType type, const Environment& env, const BallState& after) {
  if (type == ContactType::Net) {
    const NetPoint q = closestNetPoint(env.table, after.p_m);
    Vec3 n(after.p_m.x() - q.x, 0.0, after.p_m.z() - q.z);
    if (n.norm() < 1e-12) return kInf;
    return after.v_mps.dot(n.normalized());
  }
  return after.v_mps.z();
}

constexpr ContactType kStaticTypes[] = {ContactType::Table, ContactType::Net, ContactType::Floor};

}  // namespace

PropagationResult Propagator::propagate(const BallState& s, double t0_s, double t1_s,
                                        std::vector<ContactEvent>* events) const {
  return run(s, t0_s, t1_s, 0, events);
}

PropagationResult Propagator::untilContact(const BallState& s, double t0_s, double t_max_s,
                                           ContactMask stop_on,
                                           std::vector<ContactEvent>* events) const {
  return run(s, t0_s, t_max_s, stop_on, events);
}

PropagationResult Propagator::run(const BallState& s0, double t0_s, double t1_s,
                                  ContactMask stop_on, std::vector<ContactEvent>* events) const {
  const FlightParams& f = env_.flight;
  const double r = f.radius_m;
  PropagationResult res;
  res.state = s0;
  res.t_s = t0_s;
  BallState s = s0;
  double t = t0_s;
  while (t < t1_s) {
    double h = std::min(opt_.max_step_s, t1_s - t);
    // Near the net, keep the travel per step below a quarter radius so that a grazing touch of
    // the top band cannot enter and leave within one step.
    if ((opt_.contacts & maskOf(ContactType::Net)) &&
        std::abs(s.p_m.x()) < r + 0.05 + std::abs(s.v_mps.x()) * h) {
      const double speed = s.v_mps.norm();
      if (speed > 0) h = std::min(h, 0.25 * r / speed);
    }
    const BallState next = rk4Step(f, s, h);
    // Earliest guard crossing within the step.
    double tau_hit = kInf;
    ContactType type_hit = ContactType::Table;
    const bool first_step = t == t0_s;
    for (const ContactType type : kStaticTypes) {
      if (!(opt_.contacts & maskOf(type))) continue;
      const double g0 = guard(type, env_, s);
      // A start up to a radius inside an obstacle and moving into it (an estimate that a
      // measurement placed just past the contact) meets it at once, rather than passing
      // through. Only the given start can be so: during the run every crossing is resolved.
      if (first_step && g0 <= 0.0 && g0 > -r && isContact(type, env_, s)) {
        tau_hit = 0.0;
        type_hit = type;
        break;
      }
      const double g1 = guard(type, env_, next);
      if (!(g0 > 0.0) || g1 > 0.0 || g1 == kInf) continue;
      // Regula falsi on g(rk4(s, tau)), exact for the same integrator.
      const double b =
          illinoisRoot([&](double tau) { return guard(type, env_, rk4Step(f, s, tau)); }, 0.0, h,
                       g0, g1, opt_.time_tol_s);
      const BallState at = rk4Step(f, s, b);
      if (!isContact(type, env_, at)) continue;
      if (b < tau_hit) {
        tau_hit = b;
        type_hit = type;
      }
    }
    if (tau_hit == kInf) {
      s = next;
      t += h;
      continue;
    }
    // Resolve the contact.
    const BallState before = rk4Step(f, s, tau_hit);
    ReboundResult rb = applyContact(type_hit, env_, before);
    if (type_hit == ContactType::Net) {
      // The net is upright: a ball that leaves it slowly drops off it rather than resting on
      // it; it leaves at no less than the rest speed, so the next contact is another surface's.
      const NetPoint q = closestNetPoint(env_.table, rb.after.p_m);
      const Vec3 d(rb.after.p_m.x() - q.x, 0.0, rb.after.p_m.z() - q.z);
      const double vn = normalSpeed(type_hit, env_, rb.after);
      if (d.norm() > 1e-12 && vn < opt_.rest_speed_mps) {
        rb.after.v_mps += (opt_.rest_speed_mps - vn) * d.normalized();
      }
    }
    t += tau_hit;
    ContactEvent ev{type_hit, t, before, rb.after, rb.rolling};
    s = rb.after;
    if (events) events->push_back(ev);
    if (type_hit != ContactType::Net &&
        std::abs(normalSpeed(type_hit, env_, s)) < opt_.rest_speed_mps) {
      res.state = s;
      res.t_s = t;
      res.stop = Stop::Rest;
      res.contact = ev;
      return res;
    }
    if (stop_on & maskOf(type_hit)) {
      res.state = s;
      res.t_s = t;
      res.stop = Stop::Contact;
      res.contact = ev;
      return res;
    }
  }
  res.state = s;
  res.t_s = t1_s;
  res.stop = Stop::ReachedTime;
  return res;
}

}  // namespace rallies::physics
