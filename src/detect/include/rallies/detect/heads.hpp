#pragma once
// The detector's output heads as plain data: circle anchors at two strides, how a ball becomes
// per-cell training targets, and how raw network outputs become detections (docs/detector.md).
//
// Each head is a [anchors * 6][H / stride][W / stride] array; per anchor a, channels 6a..6a+5
// are (t_x, t_y, t_r, t_vx, t_vy, t_obj), decoded as
//   x  = (cell_x + 2 sigmoid(t_x) - 0.5) * stride         (centre may leave the cell by half)
//   r  = r_anchor * exp(clamp(t_r, -3, 3))
//   vx = t_vx * velocity_scale                           (px/ms)
//   confidence = sigmoid(t_obj)
// A ball is assigned to every anchor whose radius is within `anchor_ratio_max` of its own (the
// best anchor when none is), in its cell and the neighbouring cell nearer to it along x and y
// (three cells, each within the decodable offset range).
#include <array>
#include <span>
#include <vector>

#include "rallies/detect/detection.hpp"

namespace rallies::detect {

inline constexpr int kOutputsPerAnchor = 6;
inline constexpr int kAnchorsPerHead = 2;
inline constexpr int kHeads = 2;

struct HeadLayout {
  std::array<int, kHeads> strides{8, 16};
  /// Radii (px) of the anchors of head h: radii[h][0..1]. Four distinct radii: a radius shared
  /// by two anchors leaves one of them untrained (docs/detector.md).
  std::array<std::array<double, kAnchorsPerHead>, kHeads> radii_px{{{4.0, 7.5}, {12.0, 20.0}}};
  double velocity_scale_px_per_ms = 2.0;
  double anchor_ratio_max = 2.0;
  /// Inputs must be a multiple of this (the largest stride).
  [[nodiscard]] int multiple() const { return strides[1]; }
};

/// Dense targets of one input for one head, each [anchors][rows][cols] row-major.
struct HeadTargets {
  int rows = 0, cols = 0;
  std::vector<float> objectness;  ///< 1 at assigned cells, 0 elsewhere
  std::vector<float> positive;    ///< 1 where position and radius are trained
  std::vector<float> velocity_mask;
  std::vector<float> offset_x, offset_y;      ///< decoded centre offset in cells: 2 sigmoid - 0.5
  std::vector<float> log_radius;              ///< log(r / r_anchor), the raw t_r
  std::vector<float> velocity_x, velocity_y;  ///< v / velocity_scale, the raw t_v
};

/// Targets of the balls in an input of `width` x `height` px (multiples of the largest stride;
/// throws Error otherwise). Balls outside the input are ignored.
std::array<HeadTargets, kHeads> encodeTargets(std::span<const BallTarget> balls, int width,
                                              int height, const HeadLayout& layout);

/// Detections with confidence >= `threshold` from raw head outputs (each
/// [anchors * 6][rows][cols], rows = height / stride), offset by (x0, y0) px, before
/// suppression.
std::vector<Detection> decodeHeads(const std::array<std::span<const float>, kHeads>& heads,
                                   int width, int height, const HeadLayout& layout,
                                   double threshold, double x0_px = 0, double y0_px = 0,
                                   TimeUs t_us = 0);

/// Flip averaging: each of `plain`'s answers averaged (position, radius, velocity, confidence)
/// with the nearest answer of each variant within max(2, r) px, the variants' answers already
/// mapped back to the plain crop; variants without one nearby are left out of its mean. Returns
/// the averages in decreasing confidence after circle suppression at `nms_iou`.
std::vector<Detection> averageFlipVariants(std::vector<Detection> plain,
                                           std::span<const std::vector<Detection>> variants,
                                           double nms_iou);

/// Raw outputs that decode exactly to the given targets (the inverse of decodeHeads on
/// assigned cells; objectness logit +-`logit` elsewhere). For tests and for checking a layout.
std::array<std::vector<float>, kHeads> rawFromTargets(const std::array<HeadTargets, kHeads>& t,
                                                      float logit = 8.0F);

}  // namespace rallies::detect
