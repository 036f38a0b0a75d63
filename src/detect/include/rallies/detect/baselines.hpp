#pragma once
// The four prior event-based ball detectors of the paper's Table IV, by name.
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

/// "median", "particle", "eros-hough", "alberico".
std::vector<std::string> baselineNames();

/// The method called `name` for a sensor; an unknown name is an Error.
std::unique_ptr<BaselineTracker> makeBaseline(const std::string& name, const SensorGeometry& sensor,
                                              const BaselineConfigs& configs = {});

}  // namespace rallies::detect
