#pragma once
// A rig: the calibrated cameras of one lab, and the play volume they must cover.
// World frame: origin at the centre of the table surface, x along the table's length (player A
// at x < 0, player B at x > 0), y along the net, z up. Metres.
#include <filesystem>
#include <string>
#include <vector>

#include "rallies/core/camera.hpp"

namespace rallies {

/// Axis-aligned box of ball-centre positions that the rig must observe.
struct PlayVolume {
  Vec3 min_m{-2.87, -1.0, -0.36};
  Vec3 max_m{2.87, 1.0, 1.24};
  /// Points below the table surface and over the table are hidden by it and not counted.
  bool exclude_under_table = true;
};

struct Rig {
  std::string name;
  std::string description;
  std::vector<CameraModel> cameras;
  PlayVolume volume;

  [[nodiscard]] std::vector<std::size_t> indicesOf(CameraKind kind) const;
  [[nodiscard]] const CameraModel& camera(const std::string& name) const;  ///< throws Error
};

/// Bounds of a rig file's values (docs/formats.md, "Rigs"): beyond them a number is a typo.
inline constexpr int kMaxResolutionPx = 16384;     ///< per side
inline constexpr double kMinFocalPx = 1.0;         ///< fx, fy
inline constexpr double kMaxFocalPx = 1e5;         ///< fx, fy
inline constexpr double kMaxLabDistanceM = 100.0;  ///< |coordinate| of positions, look_at, volume

/// Reads and validates a rig file. Errors name the file, line and key.
/// A camera's name: 1 to 64 letters, digits, '_', '-' or '.' (not first); it names the camera's
/// files.
bool validCameraName(const std::string& name);
Rig loadRig(const std::filesystem::path& file);
Rig parseRig(const std::string& yaml_text, const std::string& source);
/// Writes a rig as YAML that parseRig reads back exactly (rotations written as matrices).
std::string rigToYaml(const Rig& rig);
void saveRig(const Rig& rig, const std::filesystem::path& file);
/// Checks every camera and that names are unique.
void validate(const Rig& rig);

/// How many cameras of each kind see each point of a grid over the play volume.
struct CoveragePoint {
  Vec3 p_m;
  int event_cameras = 0;
  int frame_cameras = 0;
};
struct Coverage {
  double step_m = 0;              ///< the requested grid step
  Vec3 spacing_m{0, 0, 0};        ///< the grid's actual spacing per axis, at most step_m
  Eigen::Vector3i size{0, 0, 0};  ///< grid points per axis, before excluding any
  std::vector<CoveragePoint> points;
  int min_event = 0;
  int min_frame = 0;
  double share_frame_at_least_3 = 0;  ///< share of points seen by >= 3 frame cameras
  double share_event_at_least_2 = 0;  ///< share of points seen by >= 2 event cameras
};
/// Counts the cameras that see each point of a regular grid over the play volume. Along each axis
/// the grid runs from the volume's min to its max, both included, with the largest spacing not
/// above `step_m` that divides the span evenly. Points under the table are left out when the
/// volume says so. A point counts as seen when it projects inside the image with `margin_px` to
/// spare; occlusion (by the table, the net, players) is not modelled. Throws Error for a step that
/// is not positive or gives more than 2e7 points.
Coverage computeCoverage(const Rig& rig, double step_m, double margin_px = 10.0);

}  // namespace rallies
