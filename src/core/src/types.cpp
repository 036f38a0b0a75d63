#include "rallies/core/types.hpp"

#include "rallies/core/error.hpp"

namespace rallies {

Pose lookAt(const Vec3& position, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - position).normalized();
  Vec3 x = z.cross(up);
  if (x.norm() < 1e-9 || !(target - position).allFinite() || (target - position).norm() < 1e-12) {
    throw Error("lookAt: viewing direction is zero or parallel to the up vector");
  }
  x.normalize();
  // Image y points down, so the world's `up` must map to -y.
  const Vec3 y = z.cross(x);
  Pose pose;
  pose.R.col(0) = x;
  pose.R.col(1) = y;
  pose.R.col(2) = z;
  pose.t = position;
  return pose;
}

}  // namespace rallies
