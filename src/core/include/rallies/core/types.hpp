#pragma once
// Small plain types shared by every module: vectors, poses, time.
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rallies {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat23 = Eigen::Matrix<double, 2, 3>;

/// Timestamps of events, labels and triggers, in microseconds on the rig's shared clock.
using TimeUs = std::int64_t;

inline constexpr double kPi = 3.14159265358979323846;

/// Rigid transform x_to = R x_from + t. `world_from_camera` maps camera to world coordinates.
struct Pose {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();

  [[nodiscard]] Vec3 apply(const Vec3& x) const { return R * x + t; }
  [[nodiscard]] Pose inverse() const { return Pose{R.transpose(), -R.transpose() * t}; }
};

/// Camera pose at `position` looking at `target`, in the computer-vision convention: camera x to
/// the right of the image, y down the image, z along the optical axis. `up` is the world direction
/// that should appear upwards in the image (it must not be parallel to the viewing direction).
Pose lookAt(const Vec3& position, const Vec3& target, const Vec3& up = Vec3::UnitZ());

/// Skew-symmetric matrix [a]x with [a]x b = a x b.
inline Mat3 skew(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

}  // namespace rallies
