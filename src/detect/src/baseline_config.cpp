// Reading and writing the baselines' parameters (BaselineConfigs) as YAML. One field list per
// method serves both directions, so the file layout and the structs cannot drift apart.
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string_view>
#include <type_traits>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/baselines.hpp"

namespace rallies::detect {
namespace {

// Calls v(key, field, lo, hi) for every parameter of a method.
template <class V>
void fields(MedianFilterConfig& c, V&& v) {
  v("roi_half_size_px", c.roi_half_size_px, 1, 1000);
  v("window_us", c.window_us, 1, 1000000);
  v("max_events", c.max_events, 1, 1000000);
  v("min_events", c.min_events, 1, 1000000);
  v("update_every_events", c.update_every_events, 1, 1000000);
  v("velocity_span_us", c.velocity_span_us, 1, 1000000);
}

template <class V>
void fields(ParticleFilterConfig& c, V&& v) {
  v("particles", c.particles, 1, 100000);
  v("sigma_px", c.sigma_px, 0.0, 100.0);
  v("r_min_px", c.r_min_px, 0.5, 500.0);
  v("r_max_px", c.r_max_px, 0.5, 500.0);
  v("bins", c.bins, 4, 4096);
  v("inlier_px", c.inlier_px, 0.0, 100.0);
  v("negbias", c.negbias, 0.0, 1000.0);
  v("truethresh", c.truethresh, 0.0, 1.0);
  v("roi_margin_px", c.roi_margin_px, 0, 1000);
  v("max_queue_events", c.max_queue_events, 1, 1000000);
  v("max_queue_age_us", c.max_queue_age_us, 1, 10000000);
  v("events_per_update_per_r", c.events_per_update_per_r, 0.0, 1000.0);
  v("min_events_per_update", c.min_events_per_update, 1, 100000);
  v("resample_every_step", c.resample_every_step, false, true);
  v("seed", c.seed, std::uint64_t(0), std::uint64_t(UINT64_MAX));
  v("velocity_span_us", c.velocity_span_us, 1, 1000000);
}

template <class V>
void fields(HoughCircleConfig& c, V&& v) {
  v("r_min_px", c.r_min_px, 0.5, 500.0);
  v("r_max_px", c.r_max_px, 0.5, 500.0);
  v("r_step_px", c.r_step_px, 0.1, 100.0);
  v("active_threshold", c.active_threshold, 1, 255);
  v("min_support", c.min_support, 0.0, 10.0);
  v("min_contrast", c.min_contrast, -1.0, 10.0);
  v("min_z", c.min_z, 0.0, 1000.0);
}

template <class V>
void fields(ErosHoughConfig& c, V&& v) {
  v("eros_k", c.eros_k, 1, 63);
  v("eros_alpha", c.eros_alpha, 0.0, 1.0);
  v("roi_half_size_px", c.roi_half_size_px, 1, 1000);
  v("detect_period_us", c.detect_period_us, 1, 1000000);
  v("velocity_span_us", c.velocity_span_us, 1, 1000000);
}

template <class V>
void fields(AlbericoConfig& c, V&& v) {
  v("batch_us", c.batch_us, 1, 1000000);
  v("roi_half_size_px", c.roi_half_size_px, 1, 1000);
  v("threshold", c.threshold, 0.0, 1.0);
  v("dbscan_eps", c.dbscan_eps, 1e-6, 10.0);
  v("dbscan_min_points", c.dbscan_min_points, 1, 100000);
  v("time_weight", c.time_weight, 0.0, 100.0);
  v("min_cluster_points", c.min_cluster_points, 1, 100000);
  v("min_circularity", c.min_circularity, 0.0, 1.0);
  v("r_min_px", c.r_min_px, 0.5, 500.0);
  v("r_max_px", c.r_max_px, 0.5, 500.0);
  v("sub_windows", c.sub_windows, 1, 100);
  v("min_fit_points", c.min_fit_points, 3, 100000);
  v("velocity_span_us", c.velocity_span_us, 1, 1000000);
}

// Reads the fields present in `node` (a map whose keys must all be fields, or `extra`).
template <class C>
void read(const config::Node& node, C& c, std::initializer_list<const char*> extra = {}) {
  std::vector<std::string> allowed;
  fields(c, [&](const char* key, auto&, auto, auto) { allowed.emplace_back(key); });
  for (const char* e : extra) allowed.emplace_back(e);
  if (!node.isMap()) node.fail("expected a map of parameters");
  for (auto it = node.raw().begin(); it != node.raw().end(); ++it) {
    const std::string key = it->first.as<std::string>();
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      node.fail("unknown key '" + key + "' (allowed: " + list + ")");
    }
  }
  fields(c, [&](const char* key, auto& field, auto lo, auto hi) {
    const auto child = node.get(key);
    if (!child) return;
    using T = std::decay_t<decltype(field)>;
    if constexpr (std::is_same_v<T, bool>) {
      field = child->asBool();
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      field = child->asUInt64();
    } else if constexpr (std::is_integral_v<T>) {
      const double x = child->asDouble();
      if (x != std::floor(x)) child->fail(fmt::format("expected an integer, got {:g}", x));
      field = T(config::inRange(*child, x, double(lo), double(hi)));
    } else {
      field = config::inRange(*child, child->asDouble(), double(lo), double(hi));
    }
  });
}

template <class C>
void write(std::ostream& os, const char* section, C c, const std::string& indent = "  ") {
  os << (indent.size() > 2 ? indent.substr(2) : "") << section << ":\n";
  fields(c, [&](const char* key, auto& field, auto, auto) {
    using T = std::decay_t<decltype(field)>;
    os << indent << key << ": ";
    if constexpr (std::is_same_v<T, bool>) {
      os << (field ? "true" : "false");
    } else if constexpr (std::is_floating_point_v<T>) {
      char buf[64];
      const auto r = std::to_chars(buf, buf + sizeof buf, field);  // shortest exact form
      os << std::string_view(buf, std::size_t(r.ptr - buf));
    } else {
      os << field;
    }
    os << "\n";
  });
}

void checkRadii(double lo, double hi, const std::string& where) {
  if (lo > hi)
    throw Error(fmt::format("{}: r_min_px ({:g}) exceeds r_max_px ({:g})", where, lo, hi));
}

}  // namespace

BaselineConfigs parseBaselineConfigs(const std::string& yaml, const std::string& source) {
  const config::Node root = config::Node::parse(yaml, source);
  BaselineConfigs c;
  root.allowKeys({"median", "particle", "eros_hough", "alberico"});
  if (const auto n = root.get("median")) read(*n, c.median);
  if (const auto n = root.get("particle")) read(*n, c.particle);
  if (const auto n = root.get("eros_hough")) {
    read(*n, c.eros_hough, {"hough"});
    if (const auto h = n->get("hough")) read(*h, c.eros_hough.hough);
  }
  if (const auto n = root.get("alberico")) read(*n, c.alberico);
  checkRadii(c.particle.r_min_px, c.particle.r_max_px, source + ": particle");
  checkRadii(c.eros_hough.hough.r_min_px, c.eros_hough.hough.r_max_px, source + ": eros_hough");
  checkRadii(c.alberico.r_min_px, c.alberico.r_max_px, source + ": alberico");
  if (c.median.min_events > c.median.max_events)
    throw Error(source + ": median: min_events (" + std::to_string(c.median.min_events) +
                ") must not exceed max_events (" + std::to_string(c.median.max_events) +
                "): the window could never hold enough events");
  if (c.eros_hough.eros_k % 2 == 0) throw Error(source + ": eros_hough.eros_k must be odd");
  // The decay per event, alpha^(1/k), must leave a pixel between 0 and full.
  if (!(c.eros_hough.eros_alpha > 0 && c.eros_hough.eros_alpha < 1))
    throw Error(source + ": eros_hough.eros_alpha must lie strictly between 0 and 1 (got " +
                std::to_string(c.eros_hough.eros_alpha) + ")");
  // The median and particle filters start from the shared Hough bootstrap.
  c.median.bootstrap = c.eros_hough;
  c.particle.bootstrap = c.eros_hough;
  return c;
}

BaselineConfigs loadBaselineConfigs(const std::filesystem::path& file) {
  return parseBaselineConfigs(config::readTextFile(file, "baseline config"), file.string());
}

std::string toYaml(const BaselineConfigs& c) {
  std::ostringstream os;
  write(os, "median", c.median);
  write(os, "particle", c.particle);
  write(os, "eros_hough", c.eros_hough);
  write(os, "hough", c.eros_hough.hough, "    ");
  write(os, "alberico", c.alberico);
  return os.str();
}

BaselineConfigs withParameter(const BaselineConfigs& configs, const std::string& method,
                              const std::string& key, double value) {
  std::string section = method;
  std::replace(section.begin(), section.end(), '-', '_');
  YAML::Node root = YAML::Load(toYaml(configs));
  if (!root[section]) throw Error("unknown baseline '" + method + "'");
  YAML::Node node = root[section];
  std::string rest = key;
  for (auto dot = rest.find('.'); dot != std::string::npos; dot = rest.find('.')) {
    const std::string part = rest.substr(0, dot);
    if (!node[part]) throw Error(method + ": no parameter group '" + part + "'");
    node.reset(node[part]);  // (assignment would overwrite the referenced node)
    rest = rest.substr(dot + 1);
  }
  if (!node[rest]) throw Error(method + ": no parameter '" + key + "'");
  std::ostringstream num;
  num.precision(12);
  num << value;
  node[rest] = num.str();
  std::ostringstream out;
  out << root;
  return parseBaselineConfigs(out.str(), method + "." + key);
}

}  // namespace rallies::detect
