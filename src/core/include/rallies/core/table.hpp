#pragma once
// ITTF table, net and ball dimensions, in the world frame of rig.hpp (origin at the centre of the
// table surface, x along the length, y along the net, z up).

namespace rallies {

struct TableGeometry {
  double length_m = 2.74;    ///< along x
  double width_m = 1.525;    ///< along y
  double surface_z_m = 0.0;  ///< height of the playing surface
  double floor_z_m = -0.76;  ///< floor height (the surface is 0.76 m above it)
  double net_height_m = 0.1525;
  double net_overhang_m = 0.1525;  ///< the net extends this far beyond each side line

  [[nodiscard]] double halfLength() const { return 0.5 * length_m; }
  [[nodiscard]] double halfWidth() const { return 0.5 * width_m; }
  [[nodiscard]] double netHalfWidth() const { return 0.5 * width_m + net_overhang_m; }
  /// True when (x, y) lies over the playing surface.
  [[nodiscard]] bool over(double x_m, double y_m) const {
    return x_m >= -halfLength() && x_m <= halfLength() && y_m >= -halfWidth() && y_m <= halfWidth();
  }
};

inline constexpr double kBallRadiusM = 0.020;  ///< 40 mm ball
inline constexpr double kBallMassKg = 0.0027;

}  // namespace rallies
