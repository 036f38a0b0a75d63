#include "output.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "commands.hpp"
#include "rallies/core/error.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {

void emitJson(const nlohmann::json& j, const std::string& file) {
  // File names need not be UTF-8: bytes that are not are written as U+FFFD, not an error after
  // the work is done.
  const std::string text = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  if (file.empty()) {
    if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() || std::fflush(stdout) != 0)
      throw Error("cannot write the JSON report to the standard output");
    return;
  }
  std::ofstream out(file);
  if (!out) throw Error("cannot write '" + file + "'");
  out << text;
  out.close();
  if (!out) throw Error("cannot write '" + file + "'");
}

std::string meanPm(double mean, double stddev, std::size_t n, int digits, bool sign) {
  if (n == 0) return "-";
  const std::string m =
      sign ? fmt::format("{:+.{}f}", mean, digits) : fmt::format("{:.{}f}", mean, digits);
  return n == 1 ? m : fmt::format("{} +- {:.{}f}", m, stddev, digits);
}

nlohmann::json meanStdJson(double mean, double stddev, std::size_t n) {
  if (n == 0) return nullptr;
  return {{"mean", mean}, {"std", jsonIf(n > 1, stddev)}, {"n", n}};
}

void requireDistinct(const std::vector<std::string>& names, const std::string& option) {
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (names[i] == names[j])
        throw UsageError(fmt::format("{}: '{}' is given twice", option, names[i]));
}

void prepareOutputFile(const std::string& file, const std::string& option) {
  if (file.empty()) return;
  const std::filesystem::path p(file);
  // The name given is a folder's: a mistake on the command line (exit 2).
  if (std::filesystem::is_directory(p))
    throw UsageError(option + " '" + file + "' is a folder: give a file name");
  // "dir/" names no file (and its folder would be made before the file's name is found wanting).
  if (!p.has_filename()) throw UsageError(option + " '" + file + "' ends in '/': give a file name");
  const std::filesystem::path dir = p.parent_path();
  if (dir.empty() || std::filesystem::is_directory(dir)) return;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw Error(option + " '" + file + "': cannot make the folder '" + dir.string() + "'" +
                (ec ? " (" + ec.message() + ")" : std::string()));
}

nlohmann::json readJsonFile(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw Error(file + ": cannot read");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw Error(file + ": not JSON (" + e.what() + ")");
  }
  return j;
}

nlohmann::json detectionJson(const detect::Detection& d) {
  return {{"t_us", d.t_us},
          {"x_px", d.x_px},
          {"y_px", d.y_px},
          {"r_px", d.r_px},
          {"vx_px_per_ms", d.vx_px_per_ms},
          {"vy_px_per_ms", d.vy_px_per_ms},
          {"confidence", d.confidence}};
}

DetectionsFile readDetectionsFile(const std::string& file) {
  const nlohmann::json j = readJsonFile(file);
  DetectionsFile out;
  try {
    out.camera = j.at("camera").get<std::string>();
    // Written by rallies detect since it names its recording's identity; older files lack them.
    if (j.contains("recording_id") && !j["recording_id"].is_null())
      out.recording_id = j["recording_id"].get<std::string>();
    if (j.contains("sensor")) {
      const nlohmann::json& s = j["sensor"];
      if (!s.is_array() || s.size() != 2 || !s[0].is_number_integer() ||
          !s[1].is_number_integer() || s[0].get<int>() <= 0 || s[1].get<int>() <= 0)
        throw Error(file + ": 'sensor' must be [width, height] in pixels, got " + s.dump());
      out.width_px = s[0].get<int>();
      out.height_px = s[1].get<int>();
    }
    if (j.contains("period_us")) {
      if (!j["period_us"].is_number_integer() || j["period_us"].get<long long>() <= 0)
        throw Error(file + ": 'period_us' must be a positive whole number, got " +
                    j["period_us"].dump());
      out.period_us = j["period_us"].get<long long>();
    }
    const nlohmann::json& list = j.at("detections");
    if (!list.is_array()) throw Error(file + ": 'detections' must be a list");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const nlohmann::json& d = list[i];
      const auto bad = [&](const std::string& what) {
        return Error(fmt::format("{}: detections[{}]: {}", file, i, what));
      };
      const nlohmann::json& t = d.at("t_us");
      // Up to 4e18 us: absolute (Unix-epoch) times of a camera's own file fit, overflow does not.
      if (!t.is_number_integer() || t.get<double>() < 0 || t.get<double>() > 4e18)
        throw bad("t_us must be a whole number of microseconds in [0, 4e18], got " + t.dump());
      const auto number = [&](const char* key, double lo, double hi) {
        const double v = d.at(key).get<double>();
        if (!(v >= lo && v <= hi))
          throw bad(
              fmt::format("{} must lie in [{:g}, {:g}], got {}", key, lo, hi, d.at(key).dump()));
        return v;
      };
      out.detections.push_back({t.get<TimeUs>(), number("x_px", -1e5, 1e5),
                                number("y_px", -1e5, 1e5), number("r_px", 0, 1e5),
                                number("vx_px_per_ms", -1e5, 1e5),
                                number("vy_px_per_ms", -1e5, 1e5), number("confidence", 0, 1)});
      if (out.detections.size() > 1 &&
          out.detections.back().t_us < out.detections[out.detections.size() - 2].t_us)
        throw bad("times go backwards (the detections must be in time order)");
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(file + ": not a `rallies detect --json` file (" + e.what() + ")");
  }
  return out;
}

void checkDetectionsOfRecording(const DetectionsFile& d, const std::string& file,
                                const std::filesystem::path& recording) {
  if (!d.recording_id.empty()) {
    const std::string id = sim::recordingId(recording);
    if (d.recording_id != id)
      throw Error(
          fmt::format("{}: detections of another recording than {} (its recording_id is {}, the "
                      "recording's {}): run rallies detect on {}",
                      file, recording.string(), d.recording_id, id, recording.string()));
  }
  if (d.detections.empty()) return;
  const sim::RecordingInfo info = sim::readRecordingInfo(recording, sim::FrameFiles::Optional);
  const TimeUs first = d.detections.front().t_us, last = d.detections.back().t_us;
  if (first < info.start_us || last > info.end_us)
    throw Error(fmt::format("{}: detections from {} to {} us, outside {}'s span ({} to {} us)",
                            file, first, last, recording.string(), info.start_us, info.end_us));
}

std::string Table::str() const {
  std::vector<std::size_t> w(header_.size(), 0);
  for (std::size_t i = 0; i < header_.size(); ++i) w[i] = header_[i].size();
  for (const auto& r : rows_) {
    for (std::size_t i = 0; i < r.size() && i < w.size(); ++i) w[i] = std::max(w[i], r[i].size());
  }
  std::ostringstream os;
  const auto line = [&](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < w.size(); ++i) {
      const std::string c = i < cells.size() ? cells[i] : "";
      os << (i ? "  " : "") << c << std::string(w[i] - c.size(), ' ');
    }
    os << "\n";
  };
  line(header_);
  std::size_t total = 0;
  for (auto x : w) total += x + 2;
  os << std::string(total > 2 ? total - 2 : 0, '-') << "\n";
  for (const auto& r : rows_) line(r);
  return os.str();
}

std::vector<std::filesystem::path> expandRecordings(const std::vector<std::string>& args) {
  std::vector<std::filesystem::path> out;
  for (const auto& a : args) {
    if (!std::filesystem::is_directory(a)) throw Error(a + ": not a folder");
    const auto found = sim::findRecordings(a);
    if (found.empty()) throw Error(a + ": no recording (recording.yaml) in this folder");
    out.insert(out.end(), found.begin(), found.end());
  }
  // A recording given twice (directly and in its data set) would count twice.
  std::vector<std::filesystem::path> seen;
  for (const auto& r : out) {
    std::error_code ec;
    const auto canonical = std::filesystem::weakly_canonical(r, ec);
    const auto& key = ec ? r : canonical;
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      throw Error(r.string() + ": recording given twice");
    seen.push_back(key);
  }
  return out;
}

}  // namespace rallies::cli
