#pragma once
// Event-rate statistics of recordings (the paper's Table I): per event camera the mean rate
// (events / duration) and the maximum rate over 100 ms windows, and how many events the ball
// makes (those within its image disc, from the truth, plus a margin) against the rest.
#include <filesystem>
#include <string>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/core/types.hpp"
#include "rallies/io/event_file.hpp"

namespace rallies::sim {

struct CameraStats {
  std::string name;
  std::uint64_t events = 0;
  std::uint64_t ball_events = 0;
  double duration_s = 0;
  double mean_rate_mevps = 0;
  /// Over whole 100 ms windows: those from the start and the one ending at the end; the mean if
  /// the recording is shorter than one.
  double max_rate_100ms_mevps = 0;
  /// Events and ball events per 10 ms bin from the recording's start (the last bin may be partial).
  std::vector<std::uint32_t> events_10ms;
  std::vector<std::uint32_t> ball_events_10ms;
  /// What reading the file skipped (io::ReadOptions::skip_invalid) or dropped by design.
  io::DecodeStats decode;
  /// The events recording.yaml says the file held when it was written; none where it does not
  /// say. A file that holds another number was changed or damaged since.
  std::optional<std::uint64_t> events_expected;
};

struct RecordingStats {
  std::filesystem::path dir;
  std::string lab;
  std::string preset;
  double duration_s = 0;
  double max_speed_mps = 0;
  double max_spin_rps = 0;
  /// False for a recording without truth.h5 (an imported one): its ball events, ball speed and
  /// spin are unknown (left 0) and stay out of the data set's ball share.
  bool has_truth = true;
  std::vector<CameraStats> cameras;
};

struct DatasetStats {
  std::vector<RecordingStats> recordings;
  double duration_s = 0;
  double mean_rate_mevps = 0;       ///< over cameras and time
  double max_rate_100ms_mevps = 0;  ///< over cameras and windows
  /// Median over (recording, camera) of each one's max rate over 100 ms windows: unlike the
  /// maximum over everything it does not grow with the size of the data set.
  double median_max_rate_100ms_mevps = 0;
  /// The highest mean rate of one recording (its events per camera and second): a reading of the
  /// paper's undefined "max rate" as the maximum over its recordings (docs/simulation.md).
  double max_recording_rate_mevps = 0;
  double ball_share = 0;   ///< share of events made by the ball (recordings with truth)
  bool has_truth = false;  ///< whether any recording has truth (ball_share means something)
  double max_speed_mps = 0;
  double max_spin_rps = 0;
};

/// A recording's event file that could not be read to its end (damaged, truncated): the
/// reader's message. A distinct type, so that a caller can tell it from other errors (a bad
/// recording.yaml or truth file) and offer to skip the damage.
class EventFileError : public Error {
 public:
  using Error::Error;
};

/// `ball_margin_px`: events within r + margin of the ball's image centre count as the ball's.
/// `read`: how the event files are read (with `skip_invalid`, a damaged file's readable events
/// are counted and what was skipped is in CameraStats::decode; without, an EventFileError).
RecordingStats recordingStats(const std::filesystem::path& dir, double ball_margin_px = 3.0,
                              const io::ReadOptions& read = {});
DatasetStats datasetStats(const std::vector<std::filesystem::path>& dirs,
                          double ball_margin_px = 3.0, const io::ReadOptions& read = {});
/// The same from recordings' statistics.
DatasetStats datasetStats(std::vector<RecordingStats> recordings);

/// CSV of every camera's 10 ms bins (`rallies stats --series`): recording, camera, t_ms, events,
/// ball_events, rate_mevps (events of the bin per second, in millions). Throws Error when the file
/// cannot be written.
void writeEventSeries(const DatasetStats& ds, const std::filesystem::path& path);

}  // namespace rallies::sim
