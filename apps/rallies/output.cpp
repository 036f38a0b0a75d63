#include "output.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "commands.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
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
  try {
    // parse() reads to the end: text after the JSON value (two files joined) is an error.
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error(file + ": not JSON (" + e.what() + ")");
  }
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
  const auto bad = [&](const std::string& what) { return Error(file + ": " + what); };
  if (!j.is_object())
    throw bad("not a `rallies detect --json` file (its top level is not an object)");
  const auto text = [&](const char* key, bool required) -> std::string {
    if (!j.contains(key) || j[key].is_null()) {
      if (required) throw bad(fmt::format("'{}' is missing", key));
      return {};
    }
    if (!j[key].is_string())
      throw bad(fmt::format("'{}' must be a string, got {}", key, j[key].dump()));
    const std::string v = j[key].get<std::string>();
    for (const char c : v)
      if (static_cast<unsigned char>(c) < 0x20)
        throw bad(fmt::format("'{}' holds a control character: {}", key, j[key].dump()));
    return v;
  };
  DetectionsFile out;
  out.camera = text("camera", true);
  if (out.camera.empty()) throw bad("'camera' is empty");
  // Written by rallies detect since it names its recording's identity; older files lack them.
  out.recording_id = text("recording_id", false);
  if (j.contains("sensor")) {
    const nlohmann::json& s = j["sensor"];
    const auto side = [&](std::size_t k) {
      return s[k].is_number_integer() && s[k].get<long long>() > 0 &&
             s[k].get<long long>() <= kMaxResolutionPx;
    };
    if (!s.is_array() || s.size() != 2 || !side(0) || !side(1))
      throw bad(fmt::format("'sensor' must be [width, height] in pixels (1 to {} each), got {}",
                            kMaxResolutionPx, s.dump()));
    out.width_px = s[0].get<int>();
    out.height_px = s[1].get<int>();
  }
  if (j.contains("period_us")) {
    if (!j["period_us"].is_number_integer() || j["period_us"].get<long long>() <= 0)
      throw bad("'period_us' must be a positive whole number, got " + j["period_us"].dump());
    out.period_us = j["period_us"].get<long long>();
  }
  if (!j.contains("detections")) throw bad("'detections' is missing");
  const nlohmann::json& list = j["detections"];
  if (!list.is_array()) throw bad("'detections' must be a list");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const nlohmann::json& d = list[i];
    const auto badAt = [&](const std::string& what) {
      return bad(fmt::format("detections[{}]: {}", i, what));
    };
    if (!d.is_object()) throw badAt("not an object, got " + d.dump());
    const auto field = [&](const char* key) -> const nlohmann::json& {
      if (!d.contains(key)) throw badAt(fmt::format("'{}' is missing", key));
      return d[key];
    };
    const nlohmann::json& t = field("t_us");
    // Up to 4e18 us: absolute (Unix-epoch) times of a camera's own file fit, overflow does not.
    if (!t.is_number_integer() || t.get<double>() < 0 || t.get<double>() > 4e18)
      throw badAt("t_us must be a whole number of microseconds in [0, 4e18], got " + t.dump());
    const auto number = [&](const char* key, double lo, double hi) {
      const nlohmann::json& v = field(key);
      if (!v.is_number() || !(v.get<double>() >= lo && v.get<double>() <= hi))
        throw badAt(
            fmt::format("{} must be a number in [{:g}, {:g}], got {}", key, lo, hi, v.dump()));
      return v.get<double>();
    };
    out.detections.push_back({t.get<TimeUs>(), number("x_px", -1e5, 1e5), number("y_px", -1e5, 1e5),
                              number("r_px", 0, 1e5), number("vx_px_per_ms", -1e5, 1e5),
                              number("vy_px_per_ms", -1e5, 1e5), number("confidence", 0, 1)});
    if (out.detections.size() > 1 &&
        out.detections.back().t_us < out.detections[out.detections.size() - 2].t_us)
      throw badAt("times go backwards (the detections must be in time order)");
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
