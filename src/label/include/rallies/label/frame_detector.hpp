#pragma once
// Ball detection in the frame cameras' raw Bayer frames (the paper's section III-B, first stage):
// Bayer -> BGR, Gaussian blur, HSV threshold for the orange ball, a temporal motion filter against
// stationary orange things, connected components, a circularity test, the minimum enclosing
// circle and a radius plausibility test from the focal length and the ball's size.
//
// The motion filter gates whole colour components instead of intersecting pixel masks: a
// component counts when at least `min_moving_fraction` of its pixels changed against the
// camera's previous frame. The intersection the paper describes leaves only a crescent of a slow
// ball (its old and new images overlap) and would bias the centre; gating keeps the full blob.
// OpenCV stays inside the sources.
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rallies/core/camera.hpp"

namespace rallies::label {

struct FrameDetectorConfig {
  double blur_sigma_px = 0.8;  ///< Gaussian blur before thresholding; 0: none
  /// Digital numbers are mapped to 8 bits as (v - black) * 255 / (full - black) * gain.
  double gain = 1.0;
  /// HSV window on OpenCV's 8-bit scale (hue 0..180, saturation and value 0..255).
  int hue_min = 4;
  int hue_max = 22;
  int saturation_min = 170;
  int value_min = 30;
  bool motion_filter = true;
  double motion_threshold = 8.0;     ///< grey-level change (8-bit) that counts as motion
  double min_moving_fraction = 0.2;  ///< share of a component's pixels that must have changed
  int open_px = 1;           ///< radius of the opening of the colour mask (thin lines go; 0: none)
  int close_px = 1;          ///< radius of the closing of the colour mask (0: none)
  double min_area_px = 8.0;  ///< smallest component kept (holes filled)
  double min_circularity = 0.5;  ///< area / area of the minimum enclosing circle
  /// For a blob that did not move, when motion is not required (a search around a predicted
  /// ball): a ball at the top of a toss hardly moves, demosaicing artefacts on thin lines are
  /// less round.
  double min_circularity_still = 0.7;
  /// Radius plausibility: the blob's equal-area radius must lie within
  /// [(1 - tol) f R / d_max, (1 + tol) f R / d_min + blur allowance].
  double min_distance_m = 0.5;
  double max_distance_m = 9.0;  ///< the far corner of the hall from a camera
  double radius_tolerance = 0.4;
  double max_blur_px = 40.0;  ///< allowance for motion blur in the enclosing circle
};

/// Checks ranges; throws Error naming the field.
void validate(const FrameDetectorConfig& config);

/// The dark dots on a detected ball (the dotted ball of the spin stage, docs/labelling.md).
struct DotDetectorConfig {
  /// Balls smaller than this (equal-area radius) are not searched: their dots are a pixel or two.
  double min_ball_radius_px = 12.0;
  /// A dot pixel is darker than this share of the ball's local brightness (a closing of the
  /// red + green image, which removes the dots).
  double dark_ratio = 0.6;
  /// Dots whose centroid lies further out than this share of the radius are dropped: near the
  /// silhouette they are foreshortened, cut by the edge, and their centroids biased.
  double limb_fraction = 0.85;
  double min_area_px = 2.0;
  /// Dark patches larger than this share of the ball's disc are not dots (glare, occluders).
  double max_area_fraction = 0.08;
};
void validate(const DotDetectorConfig& config);

/// A blob that passed every test (holes such as the ball's dots filled).
struct BallCandidate {
  Vec2 centre_px{0, 0};  ///< centroid of the colour blob (mid-exposure position)
  double radius_px = 0;  ///< equal-area radius
  double enclosing_radius_px = 0;
  double area_px = 0;
  double circularity = 0;
  double moving_fraction = 1.0;  ///< 1 when the motion filter was not applied
};

/// Rectangle of pixels, [x0, x1) x [y0, y1).
struct PixelBox {
  int x0 = 0;
  int y0 = 0;
  int x1 = 0;
  int y1 = 0;
  [[nodiscard]] int width() const { return x1 - x0; }
  [[nodiscard]] int height() const { return y1 - y0; }
  [[nodiscard]] bool empty() const { return x1 <= x0 || y1 <= y0; }
};

/// How a frame camera stores its frames.
struct BayerFormat {
  int width_px = 0;
  int height_px = 0;
  int bit_depth = 12;
  std::string pattern = "RGGB";
  double black_level_dn = 64.0;
};

/// Statistics of the work done.
struct DetectorStats {
  std::uint64_t frames = 0;
  std::uint64_t full_frames = 0;  ///< frames searched whole
  std::uint64_t pixels_processed = 0;
  std::uint64_t components = 0;  ///< colour components seen
  std::uint64_t rejected_motion = 0;
  std::uint64_t rejected_shape = 0;  ///< circularity or radius
};

/// Detector for one frame camera; keeps the previous frame for the motion filter.
class FrameBallDetector {
 public:
  FrameBallDetector(const CameraModel& camera, BayerFormat format, FrameDetectorConfig config);
  ~FrameBallDetector();
  FrameBallDetector(FrameBallDetector&&) noexcept;
  FrameBallDetector& operator=(FrameBallDetector&&) noexcept;

  /// Detects balls in a frame (width x height raw values) inside `roi` (the whole frame when
  /// empty), then keeps the frame as the previous one. Throws Error on a wrong frame size.
  /// `expected_radius_px` (from a prediction) narrows the radius test to within the tolerance of
  /// it. With `require_motion` false a blob that did not move may pass with the stricter
  /// `min_circularity_still`: a search around a predicted ball is itself a temporal filter, and a
  /// ball at the top of a toss hardly moves. With the filter on, `require_motion` and no previous
  /// frame (the first frame, or after reset()), the frame is only remembered.
  std::vector<BallCandidate> detect(std::span<const std::uint16_t> frame,
                                    std::optional<PixelBox> roi = std::nullopt,
                                    std::optional<double> expected_radius_px = std::nullopt,
                                    bool require_motion = true);
  /// The centroids (px) of the dark dots on `ball`, a candidate of `frame` (the frame just
  /// searched; only a box around the ball is read). Empty when the ball is smaller than the
  /// config's minimum radius or lies partly outside the image.
  [[nodiscard]] std::vector<Vec2> findDots(std::span<const std::uint16_t> frame,
                                           const BallCandidate& ball,
                                           const DotDetectorConfig& config) const;
  /// Forgets the previous frame (after a gap).
  void reset();
  /// Takes `frame` as the previous frame without searching it.
  void remember(std::span<const std::uint16_t> frame);

  [[nodiscard]] const DetectorStats& stats() const;
  [[nodiscard]] const CameraModel& camera() const;
  /// The equal-area radius range the plausibility test accepts (px).
  [[nodiscard]] std::pair<double, double> radiusRange() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rallies::label
