#pragma once
// The four prior event-based ball detectors of the paper's Table IV, by name.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "rallies/detect/baseline.hpp"
#include "rallies/detect/baseline_alberico.hpp"
#include "rallies/detect/baseline_eros_hough.hpp"
#include "rallies/detect/baseline_median.hpp"
#include "rallies/detect/baseline_particle.hpp"

namespace rallies::detect {

/// Every method's parameters (defaults: docs/baselines.md).
struct BaselineConfigs {
  MedianFilterConfig median;
  ParticleFilterConfig particle;
  ErosHoughConfig eros_hough;
  AlbericoConfig alberico;
};

/// Every method's parameters from YAML: optional sections `median`, `particle`, `eros_hough`
/// (with a `hough` subsection) and `alberico`, each with the fields of its config struct
/// (docs/baselines.md). Missing keys keep their defaults; an unknown key, a value out of range or
/// of the wrong type is an Error naming the file, line and key. The median and particle filters'
/// bootstrap is the `eros_hough` section.
BaselineConfigs loadBaselineConfigs(const std::filesystem::path& file);
BaselineConfigs parseBaselineConfigs(const std::string& yaml, const std::string& source);
/// Every field, in the layout loadBaselineConfigs reads.
std::string toYaml(const BaselineConfigs& configs);
/// `configs` with one parameter changed: `method` as in makeBaseline, `key` a field of its
/// section (a dotted path for a subsection: "hough.min_z"); validated as a file would be.
BaselineConfigs withParameter(const BaselineConfigs& configs, const std::string& method,
                              const std::string& key, double value);

/// "median", "particle", "eros-hough", "alberico".
std::vector<std::string> baselineNames();

/// The method called `name` for a sensor; an unknown name is an Error.
std::unique_ptr<BaselineTracker> makeBaseline(const std::string& name, const SensorGeometry& sensor,
                                              const BaselineConfigs& configs = {});

}  // namespace rallies::detect
