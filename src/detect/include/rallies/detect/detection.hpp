#pragma once
// What the detector outputs for one window, and circle geometry on it.
#include <cstdint>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::detect {

/// Where coordinates put a pixel's centre. The events' pixel indices are in the index
/// convention; the truth and the recordings' labels are in the projected one.
enum class PixelConvention : std::uint8_t {
  Projected,  ///< pixel column c spans [c, c + 1), its centre at c + 0.5: recording labels
              ///< (projected ball centres), the truth, and the surface model's detections
  Index,      ///< pixel column c at x = c: the events' pixel indices, the real crops' labels and
              ///< the simulated crops like them, and the baselines' own positions
              ///< (BaselineTracker); for recording labels, the mapping the shipped surface model
              ///< was trained with (a mirror puts them 1 px off along the mirrored axis, a zoom
              ///< by z 0.5 (1 - z) px off)
};

/// The offset (px) to add to a coordinate in the index convention to put it in `pixels`.
constexpr double pixelOffsetPx(PixelConvention pixels) {
  return pixels == PixelConvention::Projected ? 0.5 : 0.0;
}

/// A ball found in one event window: centre and radius in sensor pixels, image-plane velocity
/// in pixels per millisecond, and the network's objectness (0..1).
struct Detection {
  TimeUs t_us = 0;
  double x_px = 0, y_px = 0, r_px = 0;
  double vx_px_per_ms = 0, vy_px_per_ms = 0;
  double confidence = 0;
};

/// A ball to learn or to compare with (a label): centre, radius, velocity. `has_velocity` false
/// leaves the velocity out of the loss.
struct BallTarget {
  double x_px = 0, y_px = 0, r_px = 0;
  double vx_px_per_ms = 0, vy_px_per_ms = 0;
  bool has_velocity = true;
};

/// Intersection over union of two discs (the lens area formula; concentric discs give
/// (r_min / r_max)^2, disjoint ones 0).
double circleIoU(double x1, double y1, double r1, double x2, double y2, double r2);

/// Circle non-maximum suppression: keeps detections in decreasing confidence, dropping those
/// whose IoU with a kept one exceeds `iou_threshold`, or whose centre lies inside a kept one's
/// disc when `drop_inside` is set.
std::vector<Detection> suppressCircles(std::vector<Detection> detections, double iou_threshold,
                                       bool drop_inside = true);

}  // namespace rallies::detect
