#include "output.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "rallies/core/error.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {

void emitJson(const nlohmann::json& j, const std::string& file) {
  const std::string text = j.dump(2) + "\n";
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
    for (const auto& d : j.at("detections"))
      out.detections.push_back(
          {d.at("t_us").get<TimeUs>(), d.at("x_px").get<double>(), d.at("y_px").get<double>(),
           d.at("r_px").get<double>(), d.at("vx_px_per_ms").get<double>(),
           d.at("vy_px_per_ms").get<double>(), d.at("confidence").get<double>()});
  } catch (const nlohmann::json::exception& e) {
    throw Error(file + ": not a `rallies detect --json` file (" + e.what() + ")");
  }
  return out;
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
  return out;
}

}  // namespace rallies::cli
