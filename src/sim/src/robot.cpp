#include "rallies/sim/robot.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::sim {

namespace {

Mat3 rotX(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix();
}
Mat3 rotY(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix();
}
Mat3 rotZ(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
}

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// Residual of a pose against the target: racket centre (m) and blade normal (scaled to metres by
// the blade's order of size, so both count alike).
constexpr double kNormalWeightM = 0.3;

Vec6 residual(const ArmGeometry& g, const ArmJoints& q, const Vec3& centre, const Vec3& normal) {
  const ArmPose p = forwardKinematics(g, q);
  Vec6 r;
  r.head<3>() = p.racket - centre;
  r.tail<3>() = kNormalWeightM * (p.tool.col(2) - normal);
  return r;
}

void clampToLimits(const ArmGeometry& g, ArmJoints& q) {
  for (std::size_t i = 0; i < 6; ++i) q[i] = std::clamp(q[i], g.lower[i], g.upper[i]);
}

}  // namespace

ArmPose forwardKinematics(const ArmGeometry& g, const ArmJoints& q) {
  ArmPose p;
  const Mat3 r1 = rotZ(g.base_yaw_rad + q[0]);
  p.base = g.base_m;
  p.shoulder = g.base_m + Vec3(0, 0, g.shoulder_height_m);
  p.elbow = p.shoulder + r1 * rotY(q[1]) * Vec3(0, 0, g.upper_arm_m);
  const Mat3 r3 = r1 * rotY(q[1] + q[2]);
  p.wrist = p.elbow + r3 * Vec3(g.forearm_m, 0, 0);
  p.tool = r3 * rotX(q[3]) * rotY(q[4]) * rotX(q[5]);
  p.flange = p.wrist + p.tool.col(0) * g.flange_m;
  p.racket = p.flange + p.tool.col(0) * g.handle_m;
  return p;
}

ArmIkResult solveArmIk(const ArmGeometry& g, const Vec3& centre, const Vec3& normal_in,
                       const ArmJoints& seed, double pull) {
  const Vec3 normal = normal_in.normalized();
  ArmJoints q = seed;
  clampToLimits(g, q);
  // First with a weak pull towards the seed, which picks one of the redundant solutions and keeps
  // the answer a continuous function of the target; then without it, so that the pull does not
  // bias the pose (the redundant direction stays where the first pass left it).
  for (const double pull_weight : {pull, 0.0}) {
    const auto cost = [&](const ArmJoints& x, const Vec6& r) {
      double c = r.squaredNorm();
      for (std::size_t i = 0; i < 6; ++i) {
        c += pull_weight * pull_weight * (x[i] - seed[i]) * (x[i] - seed[i]);
      }
      return c;
    };
    Vec6 r = residual(g, q, centre, normal);
    double c = cost(q, r);
    double lambda = 1e-3;
    for (int it = 0; it < 100 && r.norm() > 1e-9; ++it) {
      Mat6 J;
      const double h = 1e-7;
      for (int j = 0; j < 6; ++j) {
        ArmJoints qh = q;
        qh[std::size_t(j)] += h;
        J.col(j) = (residual(g, qh, centre, normal) - r) / h;
      }
      Vec6 pull_term;
      for (int i = 0; i < 6; ++i) {
        pull_term[i] = pull_weight * (q[std::size_t(i)] - seed[std::size_t(i)]);
      }
      const Mat6 A = J.transpose() * J + (lambda + pull_weight * pull_weight) * Mat6::Identity();
      const Vec6 b = -(J.transpose() * r + pull_weight * pull_term);
      const Vec6 dq = A.ldlt().solve(b);
      ArmJoints qn = q;
      for (std::size_t i = 0; i < 6; ++i) qn[i] += dq[int(i)];
      clampToLimits(g, qn);
      const Vec6 rn = residual(g, qn, centre, normal);
      const double cn = cost(qn, rn);
      if (cn < c) {
        q = qn;
        r = rn;
        c = cn;
        lambda = std::max(1e-9, lambda * 0.3);
        if (dq.norm() < 1e-12) break;
      } else {
        lambda *= 10;
        if (lambda > 1e6) break;
      }
    }
  }
  ArmIkResult out;
  out.q = q;
  const ArmPose p = forwardKinematics(g, q);
  out.position_error_m = (p.racket - centre).norm();
  out.normal_error_rad = std::acos(std::clamp(p.tool.col(2).dot(normal), -1.0, 1.0));
  return out;
}

namespace {

// The robot's racket between swings: in front of its base, a little above the table, blade
// towards the table.
RacketTimeline::Pose robotReadyPose(const ArmGeometry& g) {
  const Vec3 fwd(std::cos(g.base_yaw_rad), std::sin(g.base_yaw_rad), 0);
  RacketTimeline::Pose p;
  p.centre = g.base_m + 0.75 * fwd + Vec3(0, 0, 0.55);
  p.normal = (fwd + Vec3(0, 0, 0.15)).normalized();
  return p;
}

ArmGeometry mirrored(ArmGeometry g, Side side) {
  // The default geometry stands at B's end; at A's end the arm is mirrored through x = 0.
  if ((side == Side::A) == (g.base_m.x() > 0)) {
    g.base_m.x() = -g.base_m.x();
    g.base_yaw_rad = kPi - g.base_yaw_rad;
  }
  return g;
}

}  // namespace

RobotAnimator::RobotAnimator(Side side, std::vector<RacketHit> hits, double t0_s, double t1_s,
                             ArmGeometry geometry)
    : side_(side),
      geometry_(mirrored(geometry, side)),
      // geometry_ is initialised before racket_ (declaration order).
      racket_(std::move(hits), [ready = robotReadyPose(geometry_)](double) { return ready; }),
      t0_s_(t0_s) {
  if (!(t1_s >= t0_s)) throw Error("RobotAnimator: the time range is empty");
  // The ready posture: elbow up, forearm reaching forward, wrist turned so the blade faces the
  // table.
  const ArmJoints guess{0.0, 0.35, 1.2, 0.0, 1.2, 0.0};
  const auto ready = robotReadyPose(geometry_);
  const ArmJoints ready_q = solveArmIk(geometry_, ready.centre, ready.normal, guess).q;
  // Joints along the rally on a fixed grid, each solved from the one before (as a controller
  // tracking the racket path would), pulled towards it: the least joint motion that follows the
  // racket, instead of a fresh solution each time that may flip among the redundant ones.
  const std::size_t n = std::size_t(std::ceil((t1_s - t0_s) / kGridS)) + 2;
  grid_.reserve(n);
  ArmJoints q = ready_q;
  for (std::size_t k = 0; k < n; ++k) {
    const auto pose = racket_.at(t0_s + double(k) * kGridS);
    q = solveArmIk(geometry_, pose.centre, pose.normal, k == 0 ? ready_q : q, 0.02).q;
    grid_.push_back(q);
  }
}

physics::RacketState RobotAnimator::racketAt(double t_s) const {
  return racket_.state(t_s, geometry_.racket_radius_m);
}

ArmJoints RobotAnimator::gridJoints(double t_s) const {
  const double u = std::clamp((t_s - t0_s_) / kGridS, 0.0, double(grid_.size() - 1));
  const std::size_t k = std::min(grid_.size() - 2, std::size_t(u));
  const double f = u - double(k);
  ArmJoints q;
  for (std::size_t i = 0; i < 6; ++i) q[i] = (1 - f) * grid_[k][i] + f * grid_[k + 1][i];
  return q;
}

ArmIkResult RobotAnimator::jointsAt(double t_s) const {
  ArmIkResult r;
  r.q = gridJoints(t_s);
  const ArmPose p = forwardKinematics(geometry_, r.q);
  const auto target = racket_.at(t_s);
  r.position_error_m = (p.racket - target.centre).norm();
  r.normal_error_rad =
      std::acos(std::clamp(p.tool.col(2).dot(target.normal.normalized()), -1.0, 1.0));
  return r;
}

void RobotAnimator::primitives(double t_s, int object, std::vector<Primitive>& out) const {
  const ArmPose p = forwardKinematics(geometry_, gridJoints(t_s));
  const Vec3 white(0.82, 0.82, 0.80), grey(0.25, 0.25, 0.27), dark(0.08, 0.08, 0.08);
  const double floor_z = -0.76;
  out.push_back(capsule(Vec3(p.base.x(), p.base.y(), floor_z + 0.1), p.base, 0.14, grey, object));
  out.push_back(capsule(p.base, p.shoulder, 0.11, white, object));
  out.push_back(capsule(p.shoulder, p.elbow, 0.075, white, object));
  out.push_back(capsule(p.elbow, p.wrist, 0.06, white, object));
  out.push_back(capsule(p.wrist, p.flange, 0.045, dark, object));
  const Vec3 blade_edge = p.racket - p.tool.col(0) * geometry_.racket_radius_m;
  // The racket's handle sits in a dark clamp (a bare wooden handle is near the ball's hue).
  out.push_back(capsule(p.flange, blade_edge, 0.015, dark, object));
  out.push_back(
      disc(p.racket, p.tool.col(2), geometry_.racket_radius_m, Vec3(0.6, 0.05, 0.05), object));
}

std::vector<Primitive> cannonPrimitives(const CannonParams& c) {
  const Vec3 dir = c.direction.normalized();
  const Vec3 dark(0.12, 0.12, 0.13), grey(0.35, 0.35, 0.37);
  const double floor_z = -0.76;
  std::vector<Primitive> out;
  // The barrel's rounded end (3.5 cm radius) stops 2.5 cm short of the launch point, so the
  // 2 cm ball leaves it at once.
  const Vec3 muzzle = c.position_m - 0.06 * dir;
  const Vec3 breech = c.position_m - 0.40 * dir;
  out.push_back(capsule(breech, muzzle, 0.035, dark));
  const Vec3 body = breech + Vec3(0, 0, -0.02);
  out.push_back(box(body, Vec3(0.14, 0.14, 0.10), grey));
  out.push_back(sphere(body + Vec3(0, 0, 0.20), 0.13, grey));  // ball hopper
  out.push_back(capsule(Vec3(body.x(), body.y(), floor_z), body - Vec3(0, 0, 0.10), 0.03, dark));
  return out;
}

}  // namespace rallies::sim
