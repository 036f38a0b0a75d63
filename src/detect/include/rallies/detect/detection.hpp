#pragma once
// What the detector outputs for one window, and circle geometry on it.
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::detect {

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
