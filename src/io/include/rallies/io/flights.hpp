#pragma once
// Measured 3D ball flights (positions over time, optionally the measured spin), and the reader of
// the SpinDOE trajectory set (Gossard et al.): per flight `NNN.csv` with lines `t;x;y;z` (s, m)
// and `index.csv` with `traj_file,x_spin,y_spin,z_spin` (rad/s).
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::io {

struct MeasuredFlight {
  std::string id;
  std::vector<double> t_s;  ///< non-decreasing (the SpinDOE files round times to 1 ms)
  std::vector<Vec3> p_m;    ///< rallies world frame
  Vec3 spin_radps = Vec3::Zero();
  bool has_spin = false;
};

/// SpinDOE's frame has x along the net and y along the table; rallies has x along the table and
/// y along the net (both z up, right-handed): (x, y, z)_rallies = (y, -x, z)_spindoe. The same
/// rotation applies to spin vectors.
Vec3 spinDoeToWorld(const Vec3& v);

/// Reads every flight listed in `dir/index.csv`, or only the first `max_flights` listed when it
/// is above 0 (the lines and files after them are then neither read nor checked). Throws Error
/// naming the file and line on any malformed line, missing file, non-finite value or time going
/// backwards.
std::vector<MeasuredFlight> readSpinDoeTrajectories(const std::filesystem::path& dir,
                                                    std::size_t max_flights = 0);

/// The most time between two samples of one flight file (s); a wider gap is an error.
inline constexpr double kMaxFlightGapS = 1.0;

/// Reads one `t;x;y;z` file (SpinDOE frame, converted to the world frame).
MeasuredFlight readSpinDoeFlight(const std::filesystem::path& file);

}  // namespace rallies::io
