#pragma once
// Alberico et al. 2025: per batch of a few milliseconds, inside a window around a given position
// (their gaze; here placed from outside, the paper puts it at the ground truth), a mean-timestamp
// image, smoothed and thresholded, DBSCAN on (x / W, y / H, t), the most circular cluster
// (convex hull), and a circle fit through its hull. See docs/baselines.md.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "rallies/detect/baseline.hpp"
#include "rallies/repr/event_window.hpp"

namespace rallies::detect {

struct AlbericoConfig {
  TimeUs batch_us = 3000;     ///< events of (t - batch, t] make one detection
  int roi_half_size_px = 40;  ///< the window: a square of this half-size around the position
  /// Threshold on the smoothed mean-timestamp image (timestamps normalised to [0, 1] over the
  /// batch, 1 at its end; smoothing with the 7-tap kernel normalised to sum 1).
  double threshold = 0.1;
  double dbscan_eps = 0.05;      ///< DBSCAN radius in (x / W, y / H, time_weight * t) units
  int dbscan_min_points = 4;     ///< DBSCAN core points need this many neighbours (itself included)
  double time_weight = 0.1;      ///< weight of the normalised time coordinate in DBSCAN
  int min_cluster_points = 8;    ///< smaller clusters are ignored
  double min_circularity = 0.6;  ///< 4 pi A / P^2 of the cluster's convex hull
  double r_min_px = 3.0;         ///< hull area in [pi r_min^2, pi r_max^2] and perimeter in
  double r_max_px = 24.0;        ///< [2 pi r_min, 2 pi r_max]
  int sub_windows = 3;           ///< the cluster is split in this many time slices; the newest fits
  int min_fit_points = 6;        ///< a slice with fewer points falls back to the whole cluster
  TimeUs velocity_span_us = 3000;  ///< positions used for the velocity estimate
};

class AlbericoTracker final : public BaselineTracker {
 public:
  AlbericoTracker(SensorGeometry sensor, AlbericoConfig config = {});
  [[nodiscard]] const char* name() const override { return "alberico"; }
  /// Detects at t in the window around the hint or, with none, over the full sensor; false when
  /// no cluster passes.
  bool initialise(std::span<const Event> events, TimeUs t_us, const Detection* hint) override;
  void accept(std::span<const Event> events) override;
  /// Detects in the batch ending at t, in the window around the position last placed or, when
  /// none was placed since the last generate, around the last detection moved by its velocity.
  std::optional<Detection> generate(TimeUs t_us) override;
  [[nodiscard]] bool roiFromOutside() const override { return true; }
  void placeRoi(double x_px, double y_px) override;

 private:
  struct Point {
    float x, y;  ///< pixel
    float t;     ///< normalised mean timestamp
  };
  std::optional<Detection> detect(TimeUs t_us, bool full_sensor);
  void dbscan(int box_w, int box_h, double cell_px);
  SensorGeometry sensor_;
  AlbericoConfig config_;
  repr::EventWindow window_;
  MotionHistory motion_;
  bool has_roi_ = false, placed_ = false;
  double cx_ = 0, cy_ = 0;
  std::optional<Detection> last_;
  // Scratch, reused between calls.
  std::vector<float> sum_t_, img_, tmp_;
  std::vector<std::uint16_t> count_;
  std::vector<Point> points_;
  std::vector<int> labels_, cell_head_, next_, stack_, members_;
  std::vector<std::array<double, 2>> hull_in_, hull_;
};

}  // namespace rallies::detect
