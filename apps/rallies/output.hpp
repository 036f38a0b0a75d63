#pragma once
// Writing reports: JSON to stdout or a file, and aligned text tables for people.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rallies/detect/detection.hpp"

namespace rallies::cli {

/// Prints JSON (indented) to stdout, or writes it to `file` when not empty.
void emitJson(const nlohmann::json& j, const std::string& file = "");
/// A statistic of `n` values for a table: "mean +- std" with `digits` decimals (`sign`: the mean
/// with its sign), the mean alone for one value (it has no spread), "-" for none.
std::string meanPm(double mean, double stddev, std::size_t n, int digits, bool sign = false);
/// `value` where it was measured (`present`), else null: a JSON report gives no number for
/// what nobody measured.
template <class T>
nlohmann::json jsonIf(bool present, const T& value) {
  return present ? nlohmann::json(value) : nlohmann::json(nullptr);
}
/// The same as JSON: {"mean", "std", "n"}, `std` null for one value, null for none.
nlohmann::json meanStdJson(double mean, double stddev, std::size_t n);
/// Before the work of a command that writes `file` (given by `option`): UsageError when `file`
/// is a folder or ends in '/', Error when its folder cannot be made; a missing folder is made, as
/// for every file a command writes (README), so that the work is not lost at its end. An empty
/// `file` (the option not given) passes.
void prepareOutputFile(const std::string& file, const std::string& option);
/// UsageError (exit 2) when a name is given twice to `option` (a method or convention run twice
/// would be a row twice, at twice the cost).
void requireDistinct(const std::vector<std::string>& names, const std::string& option);

/// Reads a JSON file; throws Error naming it when it cannot be read or is not JSON.
nlohmann::json readJsonFile(const std::string& file);

/// One detection as `rallies detect --json` writes it (t_us, x_px, y_px, r_px, vx_px_per_ms,
/// vy_px_per_ms, confidence).
nlohmann::json detectionJson(const detect::Detection& d);
/// One camera's `rallies detect --json` file: its camera and detections. Throws Error naming the
/// file when it is not such a file.
struct DetectionsFile {
  std::string camera;
  std::vector<detect::Detection> detections;
  std::string recording_id;  ///< sim::recordingId of its recording; empty for a bare event file
  int width_px = 0, height_px = 0;  ///< the sensor's size (0: not given)
  long long period_us = 0;          ///< the windows' period (0: not given)
};
DetectionsFile readDetectionsFile(const std::string& file);
/// Throws Error naming `file` when its detections are of another recording than `recording` (by
/// sim::recordingId; a file without one, of a bare event file, passes), or when a detection
/// lies outside the recording's time span.
void checkDetectionsOfRecording(const DetectionsFile& d, const std::string& file,
                                const std::filesystem::path& recording);

/// The recordings named on the command line: each argument is a recording or a folder of them
/// (any depth). Throws Error naming an argument that is not a folder or holds no recording.
std::vector<std::filesystem::path> expandRecordings(const std::vector<std::string>& args);

/// A text table with a header row; columns are padded to their widest cell.
class Table {
 public:
  explicit Table(std::vector<std::string> header) : header_(std::move(header)) {}
  void row(std::vector<std::string> cells) { rows_.push_back(std::move(cells)); }
  [[nodiscard]] std::string str() const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

}  // namespace rallies::cli
