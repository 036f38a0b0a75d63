#pragma once
// The detector's evaluation (the paper's Table V) against a recording's exact truth, and on the
// real event crops.
//
// Windows end every `period_us` (on the truth's 1 kHz grid) in every event camera. The truth
// ball is visible when it is in the image and less than half of its silhouette is hidden
// (truth.h5). Per window the most confident detection is the answer:
//   - detected: a visible ball and an answer at confidence >= threshold whose centre lies
//     within `match_radius_factor` radii (at least `match_min_px`) of the truth;
//   - localisation error: centre distance (px), circle IoU, velocity magnitude error (px/ms)
//     and velocity angle error (deg; only where the true image speed is at least
//     `min_speed_for_angle_px_per_ms`), over detected windows;
//   - false positive: a window without a visible ball and an answer >= threshold;
//   - in crop mode also, per window, a crop away from the ball (`ball_free_crops`): centred on a
//     random event of the window more than a crop size from the ball (players, rackets, the net;
//     the sensor centre when there is none); any answer there is a false positive.
// Modes: full frame (the paper's) or a crop of `crop_px` around a predicted position, the true
// centre plus a uniform error of up to +-`crop_jitter_px` per axis (a tracker's prediction; for
// windows without a visible ball the true centre clamped into the image).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "rallies/detect/model.hpp"
#include "rallies/io/event_crops.hpp"

namespace rallies::eval {

struct DetectorEvalConfig {
  bool full_frame = false;
  int crop_px = 96;
  double crop_jitter_px = 12.0;
  double threshold = 0.1;
  double nms_iou = 0.3;
  TimeUs period_us = 5000;                 ///< a multiple of 1000 (the truth's 1 kHz grid)
  std::size_t max_windows_per_camera = 0;  ///< 0: all
  double match_radius_factor = 2.0;
  double match_min_px = 4.0;
  double min_speed_for_angle_px_per_ms = 0.5;
  int batch = 8;
  std::uint64_t seed = 1;
  bool ball_free_crops = true;
};

struct MeanStd {
  double mean = 0, std = 0;
  std::size_t n = 0;
};

struct DetectorMetrics {
  std::size_t windows = 0;
  std::size_t visible = 0, detected = 0;
  std::size_t absent = 0, false_positives = 0;
  std::size_t ball_free = 0, ball_free_false_positives = 0;  ///< crops away from the ball
  MeanStd error_px, iou, speed_error_px_per_ms, angle_error_deg, radius_error_px;
  double median_error_px = 0;
  [[nodiscard]] double detectionRate() const {
    return visible ? double(detected) / double(visible) : 0.0;
  }
  [[nodiscard]] double falsePositiveRate() const {
    return absent ? double(false_positives) / double(absent) : 0.0;
  }
  [[nodiscard]] double ballFreeFalsePositiveRate() const {
    return ball_free ? double(ball_free_false_positives) / double(ball_free) : 0.0;
  }
};

/// The events of a window that lie on the ball's path through it: within the ball's radius plus
/// `margin_px` of the segment its centre swept over the last `window_ms`, taken as a straight
/// line along its image velocity at the window's end (the truth's). How much signal the ball
/// gave the detector, and where it lies: the centroid of those events from the ball's centre at
/// the window's end, along the motion (negative: behind it; a ball's events trail it, half the
/// swept length for an even spread) and across it (positive to the right of the motion in the
/// image, x right, y down); both 0 without events or, along and across, without motion. An event
/// of pixel (x, y) stands at its centre (x + 0.5, y + 0.5), as the truth's positions do.
struct BallPathEvents {
  std::size_t events = 0;
  double centroid_along_px = 0, centroid_across_px = 0;
};
/// An empty result for a ball without radius or position.
BallPathEvents ballPathEvents(std::span<const Event> window, const detect::BallTarget& ball,
                              double window_ms, double margin_px = 1.0);

/// One evaluated window: the truth and the answer (the most confident detection at or above
/// the threshold; confidence 0 when there is none).
struct DetectorWindow {
  std::string camera;  ///< "rally_x/ev_a1"
  TimeUs t_us = 0;
  bool visible = false;
  detect::BallTarget truth;
  detect::Detection answer;
  bool detected = false;               ///< a visible ball and an answer within the match radius
  int crop_x0_px = 0, crop_y0_px = 0;  ///< the crop's origin (0, 0 in full-frame mode)
  std::size_t events = 0;              ///< events in the window (the whole camera)
  BallPathEvents ball;                 ///< the window's events on the ball's path (visible)
};

struct DetectorEvalResult {
  DetectorMetrics all;
  std::vector<DetectorWindow> windows;  ///< every window, in evaluation order
  std::vector<std::pair<std::string, DetectorMetrics>> per_recording;  ///< "rally_x/ev_a1"
  double inference_ms_per_window = 0;
  double wall_s = 0;
};

/// Windows with a visible ball grouped by the ball's true image speed: bin i holds speeds in
/// [edges[i], edges[i + 1]) (the last bin is open above). Per bin the detection rate and, over
/// its detected windows, the mean localisation and velocity angle errors and the median offset
/// of the answer along the true motion (positive ahead of the ball; the angle and the offset only
/// where the speed reaches `min_speed_for_angle_px_per_ms`, as in the metrics).
struct SpeedBin {
  double min_px_per_ms = 0, max_px_per_ms = 0;  ///< max: +infinity for the last bin
  std::size_t visible = 0, detected = 0;
  MeanStd error_px, angle_error_deg;
  double median_along_px = 0;  ///< 0 when no window qualifies
  [[nodiscard]] double detectionRate() const {
    return visible ? double(detected) / double(visible) : 0.0;
  }
};
/// `edges` must be increasing and start at 0 (an Error otherwise).
std::vector<SpeedBin> bySpeed(const std::vector<DetectorWindow>& windows,
                              const std::vector<double>& edges,
                              double min_speed_for_angle_px_per_ms = 0.5);
/// Windows grouped by camera name without the recording part ("rally_00001/ev_b1" -> "ev_b1"),
/// names in order, each group in the order of `windows`.
std::map<std::string, std::vector<DetectorWindow>> byCameraName(
    const std::vector<DetectorWindow>& windows);
/// bySpeed per camera name (byCameraName).
std::map<std::string, std::vector<SpeedBin>> bySpeedPerCamera(
    const std::vector<DetectorWindow>& windows, const std::vector<double>& edges,
    double min_speed_for_angle_px_per_ms = 0.5);

/// One camera of one recording: its localisation error and the pixel model it was simulated
/// with (the recording's `sensor` entry), to tell what the sensor's random draws explain from
/// what the lab does.
struct CameraDraw {
  std::string lab;
  std::string camera;  ///< "rally_x/ev_a1", as in DetectorEvalResult::per_recording
  DetectorMetrics metrics;
  double contrast = 0;  ///< mean of the ON and OFF thresholds (log units)
  double cutoff_hz = 0, refractory_us = 0, shot_noise_hz = 0;
  /// The time constant of the photoreceptor's low-pass, 1 / (2 pi cutoff): how far its events
  /// lag a moving edge (ms).
  [[nodiscard]] double lagMs() const;
};
/// The cameras of `result` (evaluateDetector on `recordings`) with their draws. Throws Error
/// naming the recording when one has no sensor entry for a camera (not made by the simulator).
std::vector<CameraDraw> cameraDraws(const std::string& lab, const DetectorEvalResult& result,
                                    const std::vector<std::filesystem::path>& recordings);

/// A weighted least-squares fit over cameras of their mean localisation error:
///   error = intercept + sum over the other labs of b_lab [camera in lab] + c contrast + d lag_ms
/// each camera weighted by its detected windows (its mean's variance goes as 1 / n). A lab's
/// coefficient is its extra error over `reference_lab` (the first lab met) at the same sensor
/// draws. Standard errors from the weighted residuals, sigma^2 (X' W X)^-1.
struct DrawFit {
  struct Term {
    std::string name;  ///< "intercept", "lab B", "contrast", "lag (ms)"
    double coefficient = 0, std_error = 0;
  };
  std::string reference_lab;
  std::vector<Term> terms;
  std::size_t cameras = 0;
  double r2 = 0;  ///< weighted coefficient of determination
};
/// Cameras without a detected window are left out; throws Error when fewer cameras remain than
/// the fit has terms plus two, or when the draws do not vary enough to separate the terms.
DrawFit fitErrorOnDraws(const std::vector<CameraDraw>& cameras);

/// Windows with a visible ball grouped by the ball's true image speed (`speed_edges`, as
/// bySpeed) and within that by the events on its path (`event_edges`, increasing from 0;
/// DetectorWindow::ball): whether a lab's ball gives fewer events, and whether its error follows
/// from that. Per cell the detection rate and, over its detected windows, the mean error and the
/// median offset of the answers along the motion (as SpeedBin), and over all its windows the
/// median centroid of the path events along the motion (BallPathEvents; the along medians only
/// where the speed reaches `min_speed_for_along_px_per_ms`). Cells without windows are left out.
struct BallEventsBin {
  double min_px_per_ms = 0, max_px_per_ms = 0;  ///< max: +infinity for the last speed bin
  std::size_t min_events = 0, max_events = 0;   ///< max: SIZE_MAX for the last events bin
  std::size_t visible = 0, detected = 0;
  MeanStd error_px;
  /// Medians over the windows that have one (0 where `along_n` or `centroid_n` is 0).
  double median_along_px = 0, median_centroid_along_px = 0;
  std::size_t along_n = 0, centroid_n = 0;
  [[nodiscard]] double detectionRate() const {
    return visible ? double(detected) / double(visible) : 0.0;
  }
};
/// Both edge lists must increase and start at 0 (an Error otherwise).
std::vector<BallEventsBin> byBallEvents(const std::vector<DetectorWindow>& windows,
                                        const std::vector<double>& speed_edges,
                                        const std::vector<std::size_t>& event_edges,
                                        double min_speed_for_along_px_per_ms = 0.5);

/// Windows with a visible ball moving at least `min_speed_px_per_ms` grouped by its true image
/// speed (`speed_edges`, as bySpeed) and within that by the direction of its true image motion
/// (x right, y down): `sectors` equal sectors, the first centred on +x (right), the next
/// clockwise on the screen (down-right for 8). Whether the answers lag or lead the ball, or slip
/// to one side, in some directions of motion and not in others (a light from one side leaves a
/// ball's shaded half with fewer, later events against a bright background, so its events lie
/// off its centre in the directions that half leads). Per cell the detection rate and, over its
/// detected windows, the mean error and the mean and spread of the answers' offsets along the
/// motion (positive ahead of the ball) and across it (positive to the right of the motion, as
/// BallPathEvents), and over all its windows the median centroid of the path events along the
/// motion. Cells without windows are left out.
struct DirectionBin {
  double min_px_per_ms = 0, max_px_per_ms = 0;  ///< max: +infinity for the last speed bin
  int sector = 0;                               ///< 0 .. sectors - 1
  double centre_deg = 0;  ///< the sector's direction, atan2(vy, vx) in [0, 360): 90 = down
  std::size_t visible = 0, detected = 0;
  MeanStd error_px, along_px, across_px;
  double median_centroid_along_px = 0;  ///< 0 where `centroid_n` is 0
  std::size_t centroid_n = 0;           ///< windows with path events
  [[nodiscard]] double detectionRate() const {
    return visible ? double(detected) / double(visible) : 0.0;
  }
};
/// `speed_edges` must increase and start at 0, `sectors` lie in 1 .. 360 and
/// `min_speed_px_per_ms` be positive (an Error otherwise).
std::vector<DirectionBin> byDirection(const std::vector<DetectorWindow>& windows,
                                      const std::vector<double>& speed_edges, int sectors = 8,
                                      double min_speed_px_per_ms = 0.5);
/// "right", "down-right", ... for 8 sectors (image directions, y down); the centre in degrees
/// ("45 deg") otherwise.
std::string directionName(const DirectionBin& bin, int sectors);

/// Evaluates `model` on recordings (folders with truth.h5).
DetectorEvalResult evaluateDetector(detect::Detector& model,
                                    const std::vector<std::filesystem::path>& recordings,
                                    const DetectorEvalConfig& config,
                                    const std::function<void(double)>& progress = {});

/// How a set of estimates sits from the labels of real crops: medians of estimate minus label
/// per image axis, and along and across the motion. The motion is the direction from the crop
/// centre (31, 31), the previous label, to the label; crops whose label lies within 3 px of the
/// centre are left out of `along` / `across`. Across is positive to the right of the motion as
/// seen in the image (x right, y down).
struct LabelBias {
  Vec2 median_offset_px = Vec2::Zero();
  double median_along_px = 0, median_across_px = 0;
};
/// `estimates[k]` belongs to `labels[k]`; throws Error if the sizes differ.
LabelBias labelBias(const std::vector<Vec2>& estimates, const std::vector<Vec2>& labels);

struct RealCropsResult {
  std::size_t crops = 0, detected = 0;
  double median_error_px = 0, mean_error_px = 0;  ///< over detected crops
  double centroid_median_error_px = 0, centroid_mean_error_px = 0;
  double median_radius_px = 0;
  LabelBias bias, centroid_bias;  ///< of the answers (detected crops) and of the centroids
  /// Per crop: the answer (confidence 0 when none) and the active pixels' centroid.
  struct PerCrop {
    detect::Detection answer;
    double centroid_x_px = 0, centroid_y_px = 0;
  };
  std::vector<PerCrop> per_crop;
  [[nodiscard]] double detectionRate() const {
    return crops ? double(detected) / double(crops) : 0.0;
  }
};
/// The real crops (binary occupancy, 64 x 64): the model's most confident detection per crop
/// (a miss below `threshold`), error against the labelled centre; and the naive baseline, the
/// centroid of the active pixels.
RealCropsResult evaluateRealCrops(detect::Detector& model, const std::vector<io::EventCrop>& crops,
                                  double threshold = 0.1);

/// The recordings of a real crop set, in order, as [begin, end) crop indices: a recording starts
/// at a crop whose label is the crop centre (31, 31) exactly (the source centres each crop on the
/// previous label, and the first of a recording on its own). Crops before the first such label
/// form a recording of their own.
std::vector<std::pair<std::size_t, std::size_t>> realCropRecordings(
    const std::vector<io::EventCrop>& crops);

/// How smooth a recording's labels are as a track: each label is the step from the previous
/// label plus (31, 31), so the steps chain into positions; each position is compared with a
/// cubic in the label index fitted to the 4 positions on either side (itself left out). The
/// median distance over the recording (0 when it has fewer than 9 crops).
double labelTrackResidual(const std::vector<io::EventCrop>& crops, std::size_t begin,
                          std::size_t end);

/// One recording of the real crops (realCropRecordings), from evaluateRealCrops' answers.
struct RealCropRecording {
  std::size_t first = 0, crops = 0, detected = 0;
  std::size_t with_events = 0;  ///< crops with an event: the centroid's statistics are over these
  Vec2 median_step_px = Vec2::Zero();  ///< median of label minus (31, 31): the motion per label
  double median_error_px = 0, centroid_median_error_px = 0;
  LabelBias bias, centroid_bias;
  double label_track_residual_px = 0;
};
std::vector<RealCropRecording> realCropsByRecording(const std::vector<io::EventCrop>& crops,
                                                    const RealCropsResult& result);

/// How the answers, the centroids and the labels of real crops move against each other inside
/// their recordings (realCropRecordings): each recording's median offset of one from the other
/// is removed, and what remains is pooled over the set. `*_px`: medians of the remaining
/// distances; `answer_label_lag1`: the lag-1 autocorrelation of the answer-minus-label offset
/// over consecutive detected crops of a recording, each recording's mean removed (both axes
/// pooled): near 1 when the labels drift smoothly away from the events, near 0 for independent
/// per-crop noise, -1 for an alternating one.
struct RealCropSpread {
  std::size_t crops = 0;  ///< detected crops that have events
  double answer_label_px = 0, centroid_label_px = 0, answer_centroid_px = 0;
  double answer_label_lag1 = 0;
};
/// Throws Error if `result` does not hold one answer per crop.
RealCropSpread realCropsWithinRecordings(const std::vector<io::EventCrop>& crops,
                                         const RealCropsResult& result);

/// The image direction of a motion (x right, y down) as one of eight names: "right",
/// "down-right", "down", "down-left", "left", "up-left", "up", "up-right"; "none" for a zero
/// motion.
std::string imageDirection(const Vec2& motion_px);

/// Recordings grouped by the image direction of their median step: per group the medians over
/// its recordings of each recording's median error and offsets. Groups in the order of the names
/// above, empty ones left out.
struct RealCropDirection {
  std::string direction;
  std::size_t recordings = 0, crops = 0;
  /// The recordings with at least one answer: the answers' medians are over these only (0: the
  /// error and bias mean nothing).
  std::size_t answered_recordings = 0;
  /// The recordings with a crop that has events: the centroids' medians are over these only.
  std::size_t recordings_with_events = 0;
  double median_error_px = 0;
  LabelBias bias, centroid_bias;
};
std::vector<RealCropDirection> realCropsByDirection(const std::vector<RealCropRecording>& recs);

/// The statistics of values (mean, population std).
MeanStd meanAndStd(const std::vector<double>& v);
double medianOf(std::vector<double> v);  ///< eval::quantiles' median

}  // namespace rallies::eval
