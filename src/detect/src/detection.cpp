#include "rallies/detect/detection.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace rallies::detect {

double circleIoU(double x1, double y1, double r1, double x2, double y2, double r2) {
  if (!(r1 > 0) || !(r2 > 0)) return 0.0;
  const double d = std::hypot(x1 - x2, y1 - y2);
  const double a1 = std::numbers::pi * r1 * r1;
  const double a2 = std::numbers::pi * r2 * r2;
  if (d >= r1 + r2) return 0.0;
  if (d <= std::abs(r1 - r2)) return std::min(a1, a2) / std::max(a1, a2);
  const double c1 = std::clamp((d * d + r1 * r1 - r2 * r2) / (2 * d * r1), -1.0, 1.0);
  const double c2 = std::clamp((d * d + r2 * r2 - r1 * r1) / (2 * d * r2), -1.0, 1.0);
  const double k = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2);
  const double inter =
      r1 * r1 * std::acos(c1) + r2 * r2 * std::acos(c2) - 0.5 * std::sqrt(std::max(0.0, k));
  return inter / (a1 + a2 - inter);
}

std::vector<Detection> suppressCircles(std::vector<Detection> detections, double iou_threshold,
                                       bool drop_inside) {
  std::stable_sort(
      detections.begin(), detections.end(),
      [](const Detection& a, const Detection& b) { return a.confidence > b.confidence; });
  std::vector<Detection> kept;
  for (const Detection& d : detections) {
    bool keep = true;
    for (const Detection& k : kept) {
      if (circleIoU(d.x_px, d.y_px, d.r_px, k.x_px, k.y_px, k.r_px) > iou_threshold ||
          (drop_inside && std::hypot(d.x_px - k.x_px, d.y_px - k.y_px) < k.r_px)) {
        keep = false;
        break;
      }
    }
    if (keep) kept.push_back(d);
  }
  return kept;
}

}  // namespace rallies::detect
