#pragma once
// Top view of a camera rig: the table, the net, the play volume, every camera with its footprint
// on the table plane, and how many frame cameras see each (x, y) column of the play volume.
#include <vector>

#include "rallies/core/rig.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::viz {

struct RigViewOptions {
  int width_px = 1400;
  int height_px = 1000;
  /// Rays that miss the plane z = 0, or hit it farther than this (horizontally) from the camera,
  /// are cut at this distance.
  double max_footprint_m = 8.0;
};

/// Where a camera's image border lands on the plane z = 0: the rays through points along the four
/// image edges (corners included, in order around the image), intersected with the plane, or cut
/// at `max_distance_m` horizontally from the camera when they miss it or hit it farther away.
/// Rays pointing straight up are skipped.
std::vector<Vec2> footprintOnTable(const CameraModel& cam, double max_distance_m,
                                   int samples_per_edge = 16);

/// The data-to-pixel mapping used by drawRigTopView (equal aspect, covering the cameras and the
/// play volume).
PlotFrame rigTopViewFrame(const Rig& rig, const RigViewOptions& options = {});

/// Draws the rig seen from above. Coverage cells show the minimum over z of the frame-camera
/// count per (x, y) grid column.
Canvas drawRigTopView(const Rig& rig, const Coverage& coverage, const RigViewOptions& options = {});

}  // namespace rallies::viz
