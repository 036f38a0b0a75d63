#pragma once
// The labelling pipeline on a recording (the paper's section III-B): frame-camera detection ->
// triangulation -> contacts and free-flight segments -> per-segment cubic fits -> 1 kHz 3D
// trajectory -> labels in every event camera. Reads the recording's frames (frames/*.h5) and rig;
// the recording's contact list (truth.h5 "contacts") stands in for the paper's hand labels when
// the configuration asks for it.
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "rallies/core/triangulation.hpp"
#include "rallies/label/frame_detector.hpp"
#include "rallies/label/spin.hpp"
#include "rallies/label/trajectory_fit.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::label {

enum class ContactSource : std::uint8_t {
  Recording,  ///< the recording's contact list (hand labels); automatic when it has none
  Auto,       ///< detected from the triangulated trajectory
};

struct LabelConfig {
  FrameDetectorConfig detector;
  /// Black level of the frames (DN); negative: 1/64 of full scale (the simulator's default).
  double black_level_dn = -1.0;
  TriangulationOptions triangulation;
  double detection_sigma_px = 0.5;  ///< pixel noise assumed for the covariance
  ContactSource contacts = ContactSource::Recording;
  ContactDetectConfig contact_detection;
  FitConfig fit;
  VelocityMethod velocity = VelocityMethod::BackwardDifference;
  TimeUs label_period_us = 1000;  ///< 1 kHz
  /// Search only a region around the predicted ball once it is tracked.
  bool roi_tracking = true;
  double roi_margin_px = 60.0;  ///< added to 4 radii and the predicted motion
  /// The event-camera label is visible when the centre is in the image and the table and net
  /// (the static geometry a real lab also knows) do not hide it. Players are not modelled.
  double visibility_margin_px = 0.0;
  /// Spin from the dotted ball (dots, identification, orientation, per-flight regression).
  SpinConfig spin;
  /// Cameras whose mid-exposure time differs from the most common one by more than this are
  /// left out of the triangulation (their blob centres belong to another time): the spin
  /// cameras' short exposures.
  TimeUs triangulation_exposure_tolerance_us = 50;
};

/// Reads a label configuration (docs/labelling.md); unknown keys and bad values are errors
/// naming the file, line and key.
LabelConfig loadLabelConfig(const std::filesystem::path& file);
LabelConfig parseLabelConfig(const std::string& yaml_text, const std::string& source);

/// One frame-camera detection.
struct FrameDetection {
  std::size_t camera = 0;  ///< index into the rig's cameras
  TimeUs trigger_us = 0;
  BallCandidate candidate;
  bool used = false;          ///< an inlier of the triangulated point
  TimeUs exposure_us = 0;     ///< of its camera
  std::vector<Vec2> dots_px;  ///< dark dots on the ball (large enough balls only)
};

/// The ball's orientation at one time, from the dots of the cameras that share that
/// mid-exposure time.
struct OrientationRecord {
  TimeUs t_us = 0;  ///< mid-exposure
  int segment = -1;
  int cameras = 0;
  OrientationEstimate estimate;
};

/// A label in one event camera at one time.
struct EventLabel {
  TimeUs t_us = 0;
  Vec2 centre_px{0, 0};
  double radius_px = 0;
  Vec2 velocity_px_per_ms{0, 0};
  bool in_image = false;
  bool hidden_static = false;  ///< behind the table or net
  [[nodiscard]] bool visible() const { return in_image && !hidden_static; }
  Vec3 p_m{0, 0, 0};
  Vec3 v_mps{0, 0, 0};
  /// The segment's spin; NaN when it has none (too few orientations, or ambiguous).
  Vec3 w_radps{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(),
               std::numeric_limits<double>::quiet_NaN()};
  int segment = -1;
};

struct CameraLabels {
  std::string camera;
  std::vector<EventLabel> labels;  ///< one per trajectory sample with a segment
};

struct LabelTimings {
  double read_s = 0;
  double detect_s = 0;
  double triangulate_s = 0;
  double fit_s = 0;
  double spin_s = 0;
  double total_s = 0;
};

struct LabelResult {
  std::vector<std::string> frame_cameras;  ///< those with frames
  std::uint64_t frames = 0;
  std::uint64_t full_frames = 0;
  std::uint64_t pixels_processed = 0;
  std::vector<FrameDetection> detections;
  std::vector<TrackPoint> points;
  std::vector<std::size_t> point_outliers;          ///< from contact detection
  std::vector<ContactEstimate> recording_contacts;  ///< empty when the recording has none
  std::vector<ContactEstimate> auto_contacts;
  ContactSource contacts_used = ContactSource::Auto;
  std::vector<SegmentFit> segments;
  std::vector<TrajectorySample> trajectory;
  std::vector<CameraLabels> cameras;
  std::vector<OrientationRecord> orientations;     ///< every identified orientation (ok or not)
  std::vector<SpinEstimate> spins;                 ///< one per segment
  std::vector<std::string> triangulation_cameras;  ///< the frame cameras the triangulation uses
  TimeUs exposure_us = 0;                          ///< of the triangulation cameras
  LabelTimings timings;
};

/// Runs the pipeline. `progress(fraction)` is called now and then. Throws Error when the
/// recording has no frame files.
LabelResult labelRecording(const sim::RecordingInfo& recording, const LabelConfig& config,
                           const std::function<void(double)>& progress = {});

/// Whether the recording carries a contact list (truth.h5 `contacts`, written by the simulator;
/// an imported recording has none).
bool hasContactList(const std::filesystem::path& recording_dir);
/// The recording's contact list (truth.h5), empty when there is none.
std::vector<ContactEstimate> readRecordingContacts(const std::filesystem::path& recording_dir);

/// Labels of one event camera from the 3D trajectory.
CameraLabels projectLabels(const CameraModel& camera, const std::vector<TrajectorySample>& traj,
                           double visibility_margin_px = 0.0);

/// True when the table top or the net lies on the segment from the camera to the point.
bool hiddenByTableOrNet(const CameraModel& camera, const Vec3& p_m);

/// Writes DIR/labels/labels.h5 (docs/formats.md, "Labels").
std::filesystem::path writeLabels(const std::filesystem::path& recording_dir,
                                  const LabelResult& result, const Rig& rig);

}  // namespace rallies::label
