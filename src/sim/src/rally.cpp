#include "rallies/sim/rally.hpp"

#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::sim {

Rally ballFlight(const physics::BallState& s0, double duration_s, const physics::Environment& env,
                 const physics::PropagatorOptions& options) {
  if (!(duration_s > 0.0)) throw Error("ball flight: the duration must be positive");
  Rally r;
  r.trajectory = BallTrajectory(env.flight);
  const physics::Propagator prop(env, options);
  r.trajectory.start(s0, 0.0);
  physics::BallState x = s0;
  double t = 0.0;
  std::vector<physics::ContactEvent> events;
  const int steps = int(std::ceil(duration_s * 1000.0 - 1e-9));
  for (int k = 1; k <= steps; ++k) {
    const double t_next = std::min(duration_s, k * 1e-3);
    events.clear();
    const physics::PropagationResult res = prop.propagate(x, t, t_next, &events);
    for (const auto& ev : events) {
      r.trajectory.contact(ev.after, ev.t_s, ev.type);
      r.contacts.push_back(ev);
    }
    if (res.stop == physics::Stop::Rest) {
      r.trajectory.finish(res.t_s);
      return r;
    }
    r.trajectory.addSample(res.state, t_next);
    x = res.state;
    t = t_next;
  }
  r.trajectory.finish(duration_s);
  return r;
}

const char* toString(ShotKind kind) {
  switch (kind) {
    case ShotKind::Serve:
      return "serve";
    case ShotKind::Return:
      return "return";
    case ShotKind::Cannon:
      return "cannon";
  }
  return "unknown";
}

const char* toString(Outcome outcome) {
  switch (outcome) {
    case Outcome::Returned:
      return "returned";
    case Outcome::Missed:
      return "missed";
    case Outcome::Net:
      return "net";
    case Outcome::Out:
      return "out";
  }
  return "unknown";
}

const char* toString(RallyEnd end) {
  switch (end) {
    case RallyEnd::Miss:
      return "miss";
    case RallyEnd::Net:
      return "net";
    case RallyEnd::Out:
      return "out";
    case RallyEnd::MaxShots:
      return "max_shots";
  }
  return "unknown";
}

RallySummary summarize(const std::vector<Rally>& rallies) {
  RallySummary s;
  s.rallies = rallies.size();
  for (const Rally& r : rallies) {
    s.shots += r.shots.size();
    s.duration_s += r.duration_s();
    ++s.ends[static_cast<std::size_t>(r.end)];
    for (const Shot& shot : r.shots) {
      s.max_speed_mps = std::max(s.max_speed_mps, shot.speed_mps);
      s.max_spin_rps = std::max(s.max_spin_rps, shot.spin_rps);
      ++s.outcomes[static_cast<std::size_t>(shot.outcome)];
    }
  }
  s.mean_shots = s.rallies ? double(s.shots) / double(s.rallies) : 0.0;
  return s;
}

physics::RacketState racketForHit(const physics::BallState& in, const physics::BallState& out,
                                  double racket_restitution, double ball_radius_m) {
  const Vec3 dv = out.v_mps - in.v_mps;
  Vec3 n = dv.norm() > 1e-9 ? Vec3(dv.normalized()) : Vec3(-in.v_mps.normalized());
  if (!n.allFinite()) n = Vec3::UnitX();
  physics::RacketState racket;
  racket.normal = n;
  racket.centre_m = out.p_m - ball_radius_m * n;
  // Mirror law along the normal.
  const double vn = n.dot(dv) / (1.0 + racket_restitution) + n.dot(in.v_mps);
  // Tangentially the contact point of the leaving ball rolls on the face.
  const Vec3 contact_point_v = out.v_mps - ball_radius_m * out.w_radps.cross(n);
  const Vec3 vt = contact_point_v - n * n.dot(contact_point_v);
  racket.velocity_mps = vn * n + vt;
  return racket;
}

}  // namespace rallies::sim
