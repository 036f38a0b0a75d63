#include "rallies/io/flights.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "rallies/core/error.hpp"

namespace rallies::io {

Vec3 spinDoeToWorld(const Vec3& v) {
  return {v.y(), -v.x(), v.z()};
}

namespace {

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(line);
  while (std::getline(is, cur, sep)) out.push_back(cur);
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

double parseNumber(const std::string& text, const std::string& where) {
  std::string s = text;
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ')) s.pop_back();
  std::size_t start = 0;
  while (start < s.size() && s[start] == ' ') ++start;
  double v = 0;
  const char* b = s.data() + start;
  const char* e = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e || b == e || !std::isfinite(v)) {
    throw Error(where + ": expected a number, got '" + text + "'");
  }
  return v;
}

}  // namespace

MeasuredFlight readSpinDoeFlight(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in || std::filesystem::is_directory(file))
    throw Error("cannot read flight file '" + file.string() + "'");
  MeasuredFlight f;
  f.id = file.stem().string();
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::string where = file.string() + ":" + std::to_string(line_no);
    const auto cols = split(line, ';');
    if (cols.size() != 4) {
      throw Error(where + ": expected 't;x;y;z', got " + std::to_string(cols.size()) + " fields");
    }
    const double t = parseNumber(cols[0], where);
    const Vec3 p{parseNumber(cols[1], where), parseNumber(cols[2], where),
                 parseNumber(cols[3], where)};
    // A table-tennis lab: positions within 100 m of the table, times within a day.
    if (p.cwiseAbs().maxCoeff() > 100)
      throw Error(where + ": position (" + cols[1] + ", " + cols[2] + ", " + cols[3] +
                  ") is more than 100 m from the table");
    if (std::abs(t) > 86400) throw Error(where + ": time " + cols[0] + " s is out of range");
    // Times are stored rounded to 1 ms, so two samples may share one; going back is an error.
    if (!f.t_s.empty() && t < f.t_s.back()) {
      throw Error(where + ": time goes backwards (" + cols[0] + ")");
    }
    // One flight lasts a second or two, sampled every few milliseconds (the real set's widest
    // gap is 95 ms): a second between two samples is a damaged time, not a pause.
    if (!f.t_s.empty() && t - f.t_s.back() > kMaxFlightGapS) {
      throw Error(
          fmt::format("{}: time {} s comes {:.3g} s after the previous sample (more than "
                      "{} s within one flight: a damaged time?)",
                      where, cols[0], t - f.t_s.back(), kMaxFlightGapS));
    }
    f.t_s.push_back(t);
    f.p_m.push_back(spinDoeToWorld(p));
  }
  if (f.t_s.size() < 2) throw Error(file.string() + ": fewer than 2 samples");
  return f;
}

std::vector<MeasuredFlight> readSpinDoeTrajectories(const std::filesystem::path& dir,
                                                    std::size_t max_flights) {
  const auto index = dir / "index.csv";
  std::ifstream in(index);
  if (!in)
    throw Error("cannot read '" + index.string() + "' (is this a SpinDOE trajectory folder?)");
  std::string line;
  int line_no = 0;
  std::vector<MeasuredFlight> out;
  std::map<int, int> listed;  // trajectory number -> its line
  while ((max_flights == 0 || out.size() < max_flights) && std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::string where = index.string() + ":" + std::to_string(line_no);
    const auto cols = split(line, ',');
    if (line_no == 1) {
      if (cols.empty() || cols[0] != "traj_file") {
        throw Error(where + ": expected header 'traj_file,x_spin,y_spin,z_spin'");
      }
      continue;
    }
    if (cols.size() != 4) throw Error(where + ": expected 4 comma-separated fields");
    const double id = parseNumber(cols[0], where);
    if (id < 0 || id > 99999 || id != std::floor(id))
      throw Error(where + ": bad trajectory number '" + cols[0] + "'");
    if (const auto [it, fresh] = listed.emplace(int(id), line_no); !fresh)
      throw Error(where + ": trajectory " + cols[0] + " is listed twice (also on line " +
                  std::to_string(it->second) + ")");
    char name[32];
    std::snprintf(name, sizeof(name), "%03d.csv", static_cast<int>(id));
    MeasuredFlight f = readSpinDoeFlight(dir / name);
    f.spin_radps = spinDoeToWorld(
        {parseNumber(cols[1], where), parseNumber(cols[2], where), parseNumber(cols[3], where)});
    // Measured spins reach a few thousand rad/s (the set holds up to about 2400); the bound
    // only keeps damaged values out.
    if (f.spin_radps.norm() > 1e4)
      throw Error(where + ": spin of " + std::to_string(f.spin_radps.norm()) +
                  " rad/s is out of range (at most 1e4)");
    f.has_spin = true;
    out.push_back(std::move(f));
  }
  if (out.empty()) throw Error(index.string() + ": lists no trajectories");
  return out;
}

}  // namespace rallies::io
