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
    std::fwrite(text.data(), 1, text.size(), stdout);
    return;
  }
  std::ofstream out(file);
  if (!out) throw Error("cannot write '" + file + "'");
  out << text;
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
