#pragma once
// Recordings of a lab of one's own: event files (RAW EVT 2.0/2.1/3.0, DAT, HDF5) and frame files
// of real cameras, with the rig they were calibrated in, assembled into a recording folder that
// every command reads as it reads a simulated one (label, detect, train, track, stats, render).
// It has no truth.h5: what compares with the truth (eval detector, label --check) is for
// simulated recordings.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::sim {

struct ImportConfig {
  std::filesystem::path rig_file;  ///< the rig (formats.md): every camera given must be in it
  std::string lab = "own";         ///< the recording's lab name (letters, digits, '_', '-')
  std::vector<std::pair<std::string, std::filesystem::path>> event_files;  ///< camera, file
  std::vector<std::pair<std::string, std::filesystem::path>> frame_files;  ///< camera, file
  bool symlink = false;              ///< link to the files (absolute) instead of copying them
  std::optional<bool> evt21_legacy;  ///< EVT 2.1 byte order, as io::ReadOptions
  std::string version;               ///< written into recording.yaml
};

struct ImportedFile {
  std::string camera;
  std::filesystem::path source;  ///< the file given
  std::string file;              ///< its path in the recording
  std::uint64_t count = 0;       ///< events or frames
  TimeUs first_us = 0, last_us = 0;
  /// Converted to EVT 3.0 (every event and trigger kept) where a later reader could not read the
  /// file as the import did: its header gives no sensor size (old RAW, DAT; the rig camera's is
  /// written), or it is EVT 2.1 whose header does not give the byte order (taken from the data
  /// or from ImportConfig::evt21_legacy, which later readers would not have). Why, or empty.
  std::string converted;
  std::uint64_t triggers = 0;  ///< event files: the trigger edges they recorded
  /// Frame files: the median of each frame's trigger time minus the nearest rising trigger edge
  /// an event camera recorded, for the event camera where it is furthest from 0 (0 when every
  /// file is on one clock, as formats.md asks); none when no event file holds a trigger. Event
  /// files: the same for their own rising edges against each other event camera's; none unless
  /// two event files hold triggers.
  std::optional<double> trigger_offset_us;
  std::string trigger_offset_camera;  ///< that event camera
  /// Event files: whether the time span meets another file's (false: another clock, likely;
  /// true when it is the only file).
  bool shares_time = true;
};

struct ImportSummary {
  TimeUs start_us = 0, end_us = 0;  ///< first time of any file, one past the last
  std::vector<ImportedFile> event_files, frame_files;
};

/// Checks every file against the rig (camera known and of its kind, sensor or frame size equal
/// to the rig's, a camera named in a file's header being that one, every event read without
/// error, times within [0, 1e15] us) and writes the recording folder `dir`: rig.yaml,
/// recording.yaml, events/<camera>.<ext> (a file without its sensor size or an EVT 2.1 file
/// without its byte order converted to events/<camera>.raw, EVT 3.0), frames/<camera>.h5. `dir`
/// must not exist or be empty. Reads the result back with readRecordingInfo; on any error nothing
/// is left behind. Throws Error naming the file or camera. `progress` (optional) hears each file as
/// it is done.
ImportSummary importRecording(const ImportConfig& config, const std::filesystem::path& dir,
                              const std::function<void(const ImportedFile&)>& progress = {});

}  // namespace rallies::sim
