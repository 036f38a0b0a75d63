#include "rallies/sim/player.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace rallies::sim {

double smoothStep5(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

PlayerLook randomPlayerLook(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // ITTF rules ask for clothing of a colour clearly different from the ball's: colours with an
  // orange-to-yellow hue (10 to 60 degrees) and a clear saturation are drawn again.
  const auto colour = [&] {
    for (;;) {
      const Vec3 c(0.05 + 0.9 * u(rng), 0.05 + 0.9 * u(rng), 0.05 + 0.9 * u(rng));
      const double hi = c.maxCoeff();
      const double lo = c.minCoeff();
      const double sat = (hi - lo) / hi;
      double hue = 0;
      if (hi == c.x()) hue = 60.0 * (c.y() - c.z()) / (hi - lo);
      if (hue < 0) hue += 360.0;
      const bool ball_like = hi == c.x() && sat > 0.35 && hue >= 10.0 && hue <= 60.0;
      if (!ball_like) return c;
    }
  };
  PlayerLook look;
  look.shirt_rgb = colour();
  look.shorts_rgb = colour() * 0.5;
  const double tone = 0.35 + 0.55 * u(rng);
  look.skin_rgb = Vec3(0.95, 0.75, 0.6) * tone;
  look.height_m = 1.6 + 0.3 * u(rng);
  look.right_handed = u(rng) < 0.85;
  return look;
}

namespace {

constexpr double kSwingHalfS = 0.07;  // backswing / follow-through duration
constexpr double kSwingMaxM = 0.45;   // longest straight sweep on each side of the hit
constexpr double kRacketRadiusM = 0.075;

Vec3 lerp(const Vec3& a, const Vec3& b, double s) {
  return a + (b - a) * s;
}

Vec3 nlerp(const Vec3& a, const Vec3& b, double s) {
  Vec3 v = lerp(a, b, s);
  if (v.norm() < 1e-9) v = b;
  return v.normalized();
}

}  // namespace

RacketTimeline::RacketTimeline(std::vector<RacketHit> hits, std::function<Pose(double)> ready,
                               Handover handover)
    : hits_(std::move(hits)), ready_(std::move(ready)), handover_(handover) {
  std::sort(hits_.begin(), hits_.end(),
            [](const RacketHit& a, const RacketHit& b) { return a.t_s < b.t_s; });
}

namespace {

// A player's racket between swings: in front of the body, swaying a little.
RacketTimeline::Pose playerReadyPose(Side side, bool right_handed, double t_s) {
  const double facing = side == Side::A ? 1.0 : -1.0;
  const double sway = 0.02 * std::sin(2.0 * kPi * 0.9 * t_s + (side == Side::A ? 0.0 : 1.3));
  const double hand_side = right_handed ? -1.0 : 1.0;  // right of a player facing +x is -y
  RacketTimeline::Pose p;
  p.centre = Vec3(-facing * 1.85, facing * hand_side * 0.25 + sway, 0.25 + 0.5 * sway);
  p.normal = Vec3(facing, 0, 0.15).normalized();
  return p;
}

}  // namespace

RacketTimeline::Pose RacketTimeline::at(double t) const {
  if (hits_.empty()) return ready_(t);
  // Sweep pose of hit i at time t (valid within its swing window).
  const auto sweep = [&](std::size_t i, double tt) {
    const auto& h = hits_[i];
    const double speed = std::max(0.5, h.racket.velocity_mps.norm());
    const double half = std::min(kSwingHalfS, kSwingMaxM / speed);
    const double dt = std::clamp(tt - h.t_s, -half, half);
    return Pose{h.racket.centre_m + h.racket.velocity_mps * dt, h.racket.normal.normalized()};
  };
  const auto halfOf = [&](std::size_t i) {
    const double speed = std::max(0.5, hits_[i].racket.velocity_mps.norm());
    return std::min(kSwingHalfS, kSwingMaxM / speed);
  };
  // Next hit at or after t.
  std::size_t next = 0;
  while (next < hits_.size() && hits_[next].t_s < t) ++next;
  // Inside a swing window?
  for (std::size_t i : {next, next == 0 ? std::size_t(0) : next - 1}) {
    if (i < hits_.size() && std::abs(t - hits_[i].t_s) <= halfOf(i)) return sweep(i, t);
  }
  const Pose ready = ready_(t);
  // After the previous swing: recover to ready; before the next swing: prepare from the pose
  // reached so far (ready, or still recovering when the two overlap).
  Pose base = ready;
  bool recovering = false;
  if (next > 0) {
    const std::size_t i = next - 1;
    const double t_end = hits_[i].t_s + halfOf(i);
    const double recover = 0.25;
    if (t < t_end + recover) {
      const Pose from = sweep(i, t_end);
      const double s = smoothStep5((t - t_end) / recover);
      base = Pose{lerp(from.centre, ready.centre, s), nlerp(from.normal, ready.normal, s)};
      recovering = true;
      if (handover_ == Handover::Legacy) return base;
    }
  }
  if (next < hits_.size()) {
    const double t_start = hits_[next].t_s - halfOf(next);
    const double prepare = 0.25;
    if (t > t_start - prepare) {
      const Pose to = sweep(next, t_start);
      const double s = smoothStep5((t - (t_start - prepare)) / prepare);
      if (!recovering) base = ready;
      return Pose{lerp(base.centre, to.centre, s), nlerp(base.normal, to.normal, s)};
    }
  }
  return base;
}

physics::RacketState RacketTimeline::state(double t_s, double radius_m) const {
  const Pose p = at(t_s);
  const double h = 1e-3;
  physics::RacketState r;
  r.centre_m = p.centre;
  r.normal = p.normal;
  r.velocity_mps = (at(t_s + h).centre - at(t_s - h).centre) / (2 * h);
  r.radius_m = radius_m;
  return r;
}

PlayerAnimator::PlayerAnimator(Side side, std::vector<RacketHit> hits, PlayerLook look,
                               RacketTimeline::Handover handover)
    : side_(side),
      look_(look),
      facing_(side == Side::A ? 1.0 : -1.0),
      // The ready pose captures values, not `this`: animators are copied and moved.
      racket_(
          std::move(hits),
          [side, rh = look.right_handed](double t) { return playerReadyPose(side, rh, t); },
          handover) {}

physics::RacketState PlayerAnimator::racketAt(double t_s) const {
  return racket_.state(t_s, kRacketRadiusM);
}

Vec3 PlayerAnimator::handOf(const Pose& racket) const {
  // The handle points away from the blade, roughly downwards and towards the body.
  Vec3 up = Vec3::UnitZ() - racket.normal * racket.normal.z();
  if (up.norm() < 1e-6) up = Vec3::UnitX();
  up.normalize();
  return racket.centre - up * (kRacketRadiusM + 0.08);
}

void PlayerAnimator::primitives(double t, int object, std::vector<Primitive>& out) const {
  const Pose racket = racketPose(t);
  const Vec3 hand = handOf(racket);
  const double H = look_.height_m;
  const double floor_z = -0.76;
  const double side_phase = side_ == Side::A ? 0.0 : 1.3;
  const Vec3 fwd(facing_, 0, 0);
  const Vec3 right = look_.right_handed ? Vec3(0, -facing_, 0) : Vec3(0, facing_, 0);
  // The body follows a low-passed racket path (a triangular window from 0.35 s before to 0.1 s
  // after t, peaking 0.05 s before it): a player steps towards where the ball will be met, but the
  // trunk does not fly with the racket through a swing. The arm and a trunk rotation take up the
  // rest.
  // Samples of the window every 10 ms (sparser samples would each carry the racket's speed).
  constexpr int kFirst = -35, kLast = 10;
  constexpr double kStep = 0.01;
  const auto weight = [](double tau) { return 1.0 - std::abs(tau + 0.05) / 0.36; };
  Vec3 smooth = Vec3::Zero();
  double weights = 0;
  std::array<Vec3, kLast - kFirst + 1> hands;
  for (int k = kFirst; k <= kLast; ++k) {
    const double tau = kStep * k;
    const Pose pose = k == 0 ? racket : racketPose(t + tau);
    hands[std::size_t(k - kFirst)] = handOf(pose);
    smooth += weight(tau) * pose.centre;
    weights += weight(tau);
  }
  smooth /= weights;
  Vec3 hips = smooth - 0.45 * fwd - 0.30 * right;
  const double min_x = 1.37 + 0.25;
  if (facing_ * hips.x() > -min_x) hips.x() = -facing_ * min_x;
  // Footwork: players stay light on their feet, bouncing a little all the time.
  const double bounce = 0.015 * std::sin(2.0 * kPi * 2.2 * t + side_phase);
  hips.z() = floor_z + 0.53 * H + bounce;
  const double lean = 0.08 * std::sin(2.0 * kPi * 0.9 * t);
  Vec3 neck = hips + Vec3(0, 0, 0.30 * H) + (0.10 + 0.03 * lean) * fwd;
  Vec3 head = neck + Vec3(0, 0, 0.10 * H) + 0.02 * fwd;
  // The trunk turns towards the racket hand, up to 60 degrees either way (a smooth function of
  // the hand's direction, so a hand passing behind the body does not flip it).
  Vec3 to_hand_flat = hand - neck;
  to_hand_flat.z() = 0;
  double yaw = 0;
  if (to_hand_flat.norm() > 1e-6) {
    // Angles about z from the body's right-hand direction; at rest the hand is forward-right.
    const auto angle = [&](const Vec3& v) { return std::atan2(right.cross(v).z(), right.dot(v)); };
    yaw = kPi / 3 * std::sin(angle(to_hand_flat) - angle(fwd + right));
  }
  const Vec3 shoulder_dir = Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * right;
  Vec3 shoulder_r = neck - Vec3(0, 0, 0.03 * H) + 0.12 * H * shoulder_dir;
  Vec3 shoulder_l = neck - Vec3(0, 0, 0.03 * H) - 0.12 * H * shoulder_dir;
  // Two-link arm to the hand. A hand out of the arm's horizontal reach pulls the body after it (a
  // lunge), low-passed with the same window as the body so that the trunk never moves with the
  // racket's speed; what the lunge does not cover, the arm's clamp below does.
  const double l1 = 0.19 * H, l2 = 0.17 * H;
  {
    const auto lungeFor = [&](const Vec3& h) -> Vec3 {
      Vec3 flat = h - shoulder_r;
      // A hand far below or above the shoulder: the horizontal reach never drops under 60 % of
      // the arm, and a lunge is at most 0.6 m.
      const double dz = std::min(std::abs(flat.z()), 0.8 * (l1 + l2));
      flat.z() = 0;
      const double reach_flat = std::sqrt(std::pow(0.98 * (l1 + l2), 2) - dz * dz);
      if (flat.norm() <= reach_flat) return Vec3::Zero();
      return flat * (std::min(0.6, flat.norm() - reach_flat) / flat.norm());
    };
    Vec3 shift = Vec3::Zero();
    for (int k = kFirst; k <= kLast; ++k) {
      shift += weight(kStep * k) * lungeFor(hands[std::size_t(k - kFirst)]);
    }
    shift /= weights;
    // Never over the table.
    const double room = (-facing_ * min_x) - hips.x();  // how far the hips may move along x
    if (facing_ * (shift.x() - room) > 0) shift.x() = room;
    for (Vec3* p : {&hips, &neck, &head, &shoulder_r, &shoulder_l}) *p += shift;
  }
  Vec3 to_hand = hand - shoulder_r;
  double d = to_hand.norm();
  Vec3 hand_pt = hand;
  // The elbow never locks straight (near full extension it would swing fast for a small hand
  // motion).
  const double reach = 0.97 * (l1 + l2);
  if (d > reach) {
    hand_pt = shoulder_r + to_hand * (reach / d);
    to_hand = hand_pt - shoulder_r;
    d = to_hand.norm();
  }
  const Vec3 axis = to_hand / std::max(d, 1e-6);
  Vec3 pole = (-Vec3::UnitZ() + 0.5 * right);
  pole = (pole - axis * pole.dot(axis));
  if (pole.norm() < 1e-6) pole = right;
  pole.normalize();
  const double a = (l1 * l1 - l2 * l2 + d * d) / (2 * std::max(d, 1e-6));
  const double hgt = std::sqrt(std::max(0.0, l1 * l1 - a * a));
  const Vec3 elbow = shoulder_r + axis * a + pole * hgt;
  // Free arm forward for balance.
  const Vec3 elbow_l = shoulder_l - Vec3(0, 0, 0.16 * H) + 0.08 * fwd;
  const Vec3 hand_l = elbow_l + 0.14 * H * fwd + Vec3(0, 0, 0.03);
  // Legs, knees slightly bent.
  const Vec3 hip_r = hips + 0.07 * H * right, hip_l = hips - 0.07 * H * right;
  const Vec3 foot_r = Vec3(hip_r.x(), hip_r.y(), floor_z + 0.05) + 0.10 * right - 0.10 * fwd;
  const Vec3 foot_l = Vec3(hip_l.x(), hip_l.y(), floor_z + 0.05) - 0.10 * right + 0.15 * fwd;
  const Vec3 knee_r = 0.5 * (hip_r + foot_r) + 0.10 * fwd;
  const Vec3 knee_l = 0.5 * (hip_l + foot_l) + 0.12 * fwd;
  const double limb = 0.035 * H / 1.75;
  const auto& L = look_;
  out.push_back(sphere(head, 0.11, L.skin_rgb, object));
  out.push_back(
      capsule(hips + Vec3(0, 0, 0.05), neck - Vec3(0, 0, 0.04), 0.14, L.shirt_rgb, object));
  out.push_back(capsule(shoulder_r, elbow, limb * 1.2, L.shirt_rgb, object));
  out.push_back(capsule(elbow, hand_pt, limb, L.skin_rgb, object));
  out.push_back(capsule(shoulder_l, elbow_l, limb * 1.2, L.shirt_rgb, object));
  out.push_back(capsule(elbow_l, hand_l, limb, L.skin_rgb, object));
  out.push_back(capsule(hip_r, knee_r, limb * 2.0, L.shorts_rgb, object));
  out.push_back(capsule(knee_r, foot_r, limb * 1.5, L.skin_rgb, object));
  out.push_back(capsule(hip_l, knee_l, limb * 2.0, L.shorts_rgb, object));
  out.push_back(capsule(knee_l, foot_l, limb * 1.5, L.skin_rgb, object));
  out.push_back(sphere(foot_r, 0.05, L.shoe_rgb, object));
  out.push_back(sphere(foot_l, 0.05, L.shoe_rgb, object));
  // Racket: blade and handle.
  out.push_back(disc(racket.centre, racket.normal, kRacketRadiusM, L.racket_rgb, object));
  out.push_back(capsule(hand_pt, hand, 0.015, Vec3(0.55, 0.4, 0.25), object));
}

}  // namespace rallies::sim
