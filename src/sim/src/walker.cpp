#include "rallies/sim/walker.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "rallies/core/error.hpp"

namespace rallies::sim {

namespace {

double smoothStep5Slope(double s) {  // d smoothStep5 / ds
  if (s <= 0.0 || s >= 1.0) return 0.0;
  return 30.0 * s * s * (1.0 - s) * (1.0 - s);
}

constexpr double kStrideM = 1.3;       // two steps
constexpr double kLegSwingRad = 0.45;  // each way at full speed
constexpr double kArmSwingRad = 0.35;

}  // namespace

WalkerAnimator::WalkerAnimator(WalkerPath path, PlayerLook look) : path_(path), look_(look) {
  Vec3 ab = path_.b_m - path_.a_m;
  ab.z() = 0;
  length_m_ = ab.norm();
  if (!(length_m_ >= 0.5)) throw Error("a walker's path must be at least 0.5 m long");
  if (!(path_.speed_mps > 0.0 && path_.speed_mps <= 3.0)) {
    throw Error("a walker's speed must be in (0, 3] m/s");
  }
  if (!(path_.pause_s >= 0.0)) throw Error("a walker's pause must not be negative");
  // The quintic smoothstep's peak slope is 15/8: the leg takes 15/8 L / v_peak.
  leg_s_ = 15.0 / 8.0 * length_m_ / path_.speed_mps;
}

WalkerAnimator::State WalkerAnimator::stateAt(double t_s) const {
  const double period = 2.0 * (leg_s_ + path_.pause_s);
  const double t = t_s + path_.phase_s;
  const double cycles = std::floor(t / period);
  double tau = t - cycles * period;
  State st{};
  // Each cycle: walk a -> b, pause at b turning round, walk b -> a, pause at a turning round
  // (always to its left, smoothly over the pause).
  const double per_cycle = 2.0 * length_m_;
  const double pause = std::max(path_.pause_s, 1e-9);
  if (tau < leg_s_) {
    const double u = tau / leg_s_;
    st.s_m = length_m_ * smoothStep5(u);
    st.dist_m = cycles * per_cycle + st.s_m;
    st.speed = length_m_ * smoothStep5Slope(u) / leg_s_;
    return st;
  }
  tau -= leg_s_;
  if (tau < path_.pause_s) {
    st.s_m = length_m_;
    st.dist_m = cycles * per_cycle + length_m_;
    st.yaw = kPi * smoothStep5(tau / pause);
    return st;
  }
  tau -= path_.pause_s;
  if (tau < leg_s_) {
    const double u = tau / leg_s_;
    const double back = length_m_ * smoothStep5(u);
    st.s_m = length_m_ - back;
    st.dist_m = cycles * per_cycle + length_m_ + back;
    st.speed = length_m_ * smoothStep5Slope(u) / leg_s_;
    st.yaw = kPi;
    return st;
  }
  tau -= leg_s_;
  st.s_m = 0;
  st.dist_m = (cycles + 1) * per_cycle;
  st.yaw = kPi + kPi * smoothStep5(tau / pause);
  return st;
}

Vec3 WalkerAnimator::positionOf(const State& st) const {
  Vec3 a = path_.a_m, b = path_.b_m;
  a.z() = b.z() = 0;
  return a + (b - a) * (st.s_m / length_m_);
}

Vec3 WalkerAnimator::headingOf(const State& st) const {
  Vec3 dir = path_.b_m - path_.a_m;
  dir.z() = 0;
  dir.normalize();
  return Vec3(std::cos(st.yaw) * dir.x() - std::sin(st.yaw) * dir.y(),
              std::sin(st.yaw) * dir.x() + std::cos(st.yaw) * dir.y(), 0.0);
}

Vec3 WalkerAnimator::positionAt(double t_s) const {
  return positionOf(stateAt(t_s));
}

double WalkerAnimator::speedAt(double t_s) const {
  return stateAt(t_s).speed;
}

Vec3 WalkerAnimator::headingAt(double t_s) const {
  return headingOf(stateAt(t_s));
}

void WalkerAnimator::primitives(double t_s, int object, std::vector<Primitive>& out,
                                double floor_z_m) const {
  const State st = stateAt(t_s);
  const Vec3 fwd = headingOf(st);
  const Vec3 right(fwd.y(), -fwd.x(), 0.0);
  const Vec3 up = Vec3::UnitZ();
  const double H = look_.height_m;
  // Swing amplitude with the pace (legs together when standing), phase with the distance walked
  // (feet keep step with the ground).
  const double amp = std::clamp(st.speed / path_.speed_mps, 0.0, 1.0);
  const double phi = 2.0 * kPi * st.dist_m / kStrideM;
  const double bob = 0.02 * amp * 0.5 * (1.0 - std::cos(2.0 * phi));
  Vec3 hips = positionOf(st);
  hips.z() = floor_z_m + 0.53 * H + bob;
  const Vec3 neck = hips + up * (0.30 * H) + 0.03 * fwd;
  const Vec3 head = neck + up * (0.10 * H) + 0.01 * fwd;
  const double limb = 0.035 * H / 1.75;
  const auto& L = look_;
  out.push_back(sphere(head, 0.11, L.skin_rgb, object));
  out.push_back(capsule(hips + up * 0.05, neck - up * 0.04, 0.14, L.shirt_rgb, object));
  // Legs: thigh and shin swinging about the hip, the knee bending as the leg swings forward.
  const double thigh = 0.245 * H, shin = 0.245 * H;
  for (const double side : {1.0, -1.0}) {
    const double swing = side * kLegSwingRad * amp * std::sin(phi);
    const double bend = 0.5 * amp * std::max(0.0, side * std::cos(phi));
    const Vec3 hip = hips + side * 0.07 * H * right;
    const Vec3 knee = hip + thigh * (std::sin(swing) * fwd - std::cos(swing) * up);
    const Vec3 foot = knee + shin * (std::sin(swing - bend) * fwd - std::cos(swing - bend) * up);
    out.push_back(capsule(hip, knee, limb * 2.0, L.shorts_rgb, object));
    out.push_back(capsule(knee, foot, limb * 1.5, L.skin_rgb, object));
    out.push_back(sphere(foot, 0.05, L.shoe_rgb, object));
  }
  // Arms swinging against the legs, elbows a little bent.
  const double upper = 0.19 * H, fore = 0.17 * H;
  for (const double side : {1.0, -1.0}) {
    const double swing = -side * kArmSwingRad * amp * std::sin(phi);
    const Vec3 shoulder = neck - up * (0.03 * H) + side * 0.12 * H * right;
    const Vec3 elbow = shoulder + upper * (std::sin(swing) * fwd - std::cos(swing) * up);
    const Vec3 hand = elbow + fore * (std::sin(swing + 0.3) * fwd - std::cos(swing + 0.3) * up);
    out.push_back(capsule(shoulder, elbow, limb * 1.2, L.shirt_rgb, object));
    out.push_back(capsule(elbow, hand, limb, L.skin_rgb, object));
  }
}

std::vector<WalkerAnimator> makeWalkers(int count, const LabLook& look, std::uint64_t seed) {
  if (count < 0 || count > 2) throw Error("background people: 0, 1 or 2");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<WalkerAnimator> walkers;
  const double max_x = std::min(3.5, look.cage_half_x_m - 0.5);
  for (int k = 0; k < count; ++k) {
    const double y = (k == 0 ? -1.0 : 1.0) * (look.cage_half_y_m - 0.5);
    const double len = std::min(2.0 + 2.0 * u(rng), 2.0 * max_x);
    const double centre = (max_x - 0.5 * len) * (2.0 * u(rng) - 1.0);
    WalkerPath p;
    p.a_m = Vec3(centre - 0.5 * len, y, 0);
    p.b_m = Vec3(centre + 0.5 * len, y, 0);
    if (u(rng) < 0.5) std::swap(p.a_m, p.b_m);
    p.speed_mps = 0.8 + 0.6 * u(rng);
    p.pause_s = 0.5 + 2.5 * u(rng);
    p.phase_s = 20.0 * u(rng);
    walkers.emplace_back(p, randomPlayerLook(rng));
  }
  return walkers;
}

}  // namespace rallies::sim
