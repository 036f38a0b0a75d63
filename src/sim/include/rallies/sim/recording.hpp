#pragma once
// A simulated recording on disk, laid out as a real rig's recording plus the exact truth:
//
//   DIR/recording.yaml        metadata: version, lab, preset, seed, rally, times, cameras, files
//   DIR/rig.yaml              the rig (cameras, poses, intrinsics)
//   DIR/truth.h5              tables: ball (1 kHz), contacts, shots, cameras/<name> (1 kHz)
//   DIR/events/<camera>.raw   per event camera, Prophesee EVT 3.0 (and/or .hdf5)
//   DIR/frames/<camera>.h5    per frame camera (optional): Bayer frames at the 200 Hz trigger
//
// One rally is one recording: each is an independent unit with its own seed, so a data set is a
// folder of recordings that shards across processes and machines (docs/formats.md).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rallies/core/rig.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/event_camera_sim.hpp"
#include "rallies/sim/frame_camera_sim.hpp"
#include "rallies/sim/generator.hpp"

namespace rallies::sim {

enum class EventFileKind : std::uint8_t { Evt3, Hdf5, Both };
/// The encoding of the RAW (.raw) event files (EventFileKind Evt3 or Both): EVT 3.0, as an EVK4
/// records by default, or the older EVT 2.0 and 2.1 (normal or the IMX636's legacy byte order).
enum class RawVersion : std::uint8_t { Evt3, Evt2, Evt21, Evt21Legacy };

/// The randomisation ranges of a lab's event cameras: those of the pixel model with the contrast
/// between 0.3 and 0.55 and shot noise from 0.02 to 0.3 Hz per pixel in lab A; lab B, lit at 45 %
/// of lab A's level, has more shot noise (0.15 to 0.9 Hz per pixel), as a dimmer pixel does.
/// Calibrated on the paper's Table I rates (docs/simulation.md, event rates).
EventSensorRanges labSensorRanges(char lab);

struct RecordingConfig {
  Rig rig;
  char lab = 'A';  ///< appearance of the room (LabLook)
  std::string preset_name;
  RallyPreset preset;
  physics::Environment environment;
  std::uint64_t seed = 0;       ///< data set seed
  std::size_t rally_index = 0;  ///< which rally of the data set (its own random stream)
  /// Base sensor parameters of the event cameras: the pixel model's defaults with a nominal
  /// contrast of 0.4 (docs/simulation.md, event rates).
  EventSensorConfig sensor = [] {
    EventSensorConfig c;
    c.contrast_on = c.contrast_off = 0.4;
    return c;
  }();
  bool randomise_sensor = true;  ///< draw each camera's parameters from the ranges (randomise())
  /// Light randomisation (training data): each rally's light level is the lab's times a factor
  /// drawn uniformly in [light_scale_lo, light_scale_hi], deterministic by (seed, rally), and
  /// written to recording.yaml as `light_scale`. 1, 1: the lab's own light.
  double light_scale_lo = 1.0, light_scale_hi = 1.0;
  /// The ball's colour times a factor drawn uniformly in [ball_brightness_lo,
  /// ball_brightness_hi] per rally (its own stream of (seed, rally); written to recording.yaml as
  /// `ball_brightness` and under `look` as `ball_rgb`): how far the ball stands out from the
  /// table and the room (domain randomisation of training data). 1, 1: the lab's ball.
  double ball_brightness_lo = 1.0, ball_brightness_hi = 1.0;
  /// Colour randomisation (training data): the table, floor and walls get colours drawn per rally
  /// (randomiseLook), deterministic by (seed, rally), written to recording.yaml under `look`.
  bool randomise_look = false;
  /// Light randomisation (training data): the main light's direction and the ambient share drawn
  /// per rally (randomiseLight), deterministic by (seed, rally), written under `look`.
  bool randomise_light = false;
  /// The main light set instead of the lab's: its direction (towards the light, any length, above
  /// the horizon) and the ambient share in [0, 1] (rallies simulate --light-dir, --ambient).
  /// Applied before randomise_light, which then replaces both.
  std::optional<Vec3> light_dir;
  std::optional<double> ambient;
  /// Ranges of the randomisation; empty: labSensorRanges(lab).
  std::optional<EventSensorRanges> ranges;
  EventCameraSimOptions event_options;
  /// How the players' rackets hand over from one hit's recovery to the next hit's preparation
  /// (RacketTimeline::Handover; rallies simulate --legacy-racket-handover), written to
  /// recording.yaml as `racket_handover`.
  RacketTimeline::Handover racket_handover = RacketTimeline::Handover::Blended;
  std::vector<std::string> event_cameras;  ///< empty: every event camera of the rig
  EventFileKind event_files = EventFileKind::Evt3;
  RawVersion raw_version = RawVersion::Evt3;
  bool frames = false;                     ///< also simulate the frame cameras (200 Hz Bayer)
  std::vector<std::string> frame_cameras;  ///< with `frames`: empty = every frame camera
  FrameCameraSimOptions frame_options;
  double truth_rate_hz = 1000.0;
  double max_duration_s = 0.0;  ///< 0: the whole rally; else cut after this long
  int threads = 1;              ///< event cameras simulated in parallel
  std::string version;          ///< written into the metadata
};

struct CameraSummary {
  std::string name;
  std::uint64_t events = 0;
  std::uint64_t triggers = 0;
  double mean_rate_mevps = 0;
  std::string file;
  std::uint64_t late_dropped = 0;  ///< see EventCameraSimStats::late_dropped
};

struct RecordingSummary {
  std::filesystem::path dir;
  double duration_s = 0;
  std::size_t shots = 0;
  double max_speed_mps = 0;
  double max_spin_rps = 0;
  std::vector<CameraSummary> cameras;
  std::vector<CameraSummary> frame_cameras;  ///< `events` holds the number of frames
  double wall_s = 0;
};

/// Generates the rally, simulates the cameras and writes the recording folder (created; it must
/// not exist or be empty). `progress(done_fraction)` is called from the calling thread.
RecordingSummary writeRecording(const RecordingConfig& config, const std::filesystem::path& dir,
                                const std::function<void(double)>& progress = {});

/// Players of a rally with looks drawn from the rally's seed (deterministic).
std::vector<PlayerAnimator> makePlayers(const Rally& rally, std::uint64_t seed);
/// The people of a preset's scene: none when the preset says the scene holds nobody; else a
/// player at each human side, and at a cannon's side an operator standing behind it (no hits). A
/// robot's side has no person (makeRobots).
std::vector<PlayerAnimator> makePlayers(
    const Rally& rally, std::uint64_t seed, const RallyPreset& preset,
    RacketTimeline::Handover handover = RacketTimeline::Handover::Blended);
/// The robot arms of a preset's scene: one at each robot side when the preset shows players.
std::vector<RobotAnimator> makeRobots(const Rally& rally, const RallyPreset& preset);
/// What the preset adds to the static room: the ball cannon, if it has one.
std::vector<Primitive> presetStatics(const RallyPreset& preset);

/// A recording read back: metadata, rig, and where its files are.
struct RecordingInfo {
  std::filesystem::path dir;
  Rig rig;
  std::string lab;
  std::string preset;
  std::uint64_t seed = 0;
  std::size_t rally_index = 0;
  /// Whether recording.yaml gives the seed and the rally (a simulated recording does; an imported
  /// one does not, and seed and rally_index are then 0).
  bool has_seed = false;
  TimeUs start_us = 0;
  TimeUs end_us = 0;
  std::vector<std::pair<std::string, std::filesystem::path>> event_files;  ///< camera, file
  /// The pixel model each event camera was simulated with (its `sensor` entry), parallel to
  /// event_files; empty where recording.yaml has none (recordings not made by the simulator).
  std::vector<std::optional<EventSensorConfig>> event_sensors;
  /// The events each event camera's file held when it was written (its `events` entry, written by
  /// `rallies simulate` and `rallies import`), parallel to event_files; empty where not given.
  std::vector<std::optional<std::uint64_t>> event_counts;
  std::vector<std::pair<std::string, std::filesystem::path>> frame_files;  ///< camera, file
  /// Frame cameras whose file is gone (FrameFiles::Optional only): a recording whose frames were
  /// removed after labelling (`scripts/detector-data` with RALLIES_DROP_FRAMES=1).
  std::vector<std::string> missing_frame_cameras;
  /// The truth file recording.yaml names (`truth`: a simulated recording's truth.h5), empty where
  /// it names none (an imported recording); whether it is there is the reader's to check.
  std::string truth_file;
};
/// The latest time a recording may hold (us, about 30 years: beyond it, times would not fit the
/// events'): recording.yaml's start_us and end_us, and every file `rallies import` takes.
inline constexpr TimeUs kMaxRecordingTimeUs = 1'000'000'000'000'000;
/// A recording's lab name: 1 to 32 letters, digits, '_' or '-' (A and B are the simulated labs;
/// an imported recording names its own).
bool validLabName(const std::string& name);
/// Whether a recording's frame files must be there: the labelling and the frame renderer need
/// them; what reads only events, labels and truth does not.
enum class FrameFiles : std::uint8_t { Required, Optional };
/// Reads DIR/recording.yaml and DIR/rig.yaml; throws Error naming what is missing (a missing
/// frame file only with FrameFiles::Required; with Optional it is left out of frame_files and
/// named in missing_frame_cameras).
RecordingInfo readRecordingInfo(const std::filesystem::path& dir,
                                FrameFiles frames = FrameFiles::Required);
/// A recording's identity: 16 hex digits of a 64-bit FNV-1a hash of its recording.yaml (what
/// `rallies detect` writes beside its detections, so that `track` and `render` can tell a
/// detections file of another recording, or of an earlier one simulated into the same folder).
/// Throws Error when the folder has no recording.yaml.
std::string recordingId(const std::filesystem::path& dir);
/// The event file of `camera` in `info`; throws Error naming the recording and its event cameras
/// when it has no such camera.
std::filesystem::path eventFile(const RecordingInfo& info, const std::string& camera);
/// The recording folders under `dir` at any depth (dir itself when it is one; a data set of data
/// sets works), sorted by path. Throws Error when there is none.
std::vector<std::filesystem::path> findRecordings(const std::filesystem::path& dir);

}  // namespace rallies::sim
