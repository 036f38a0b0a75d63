#include "rallies/core/error.hpp"
#include "rallies/detect/baselines.hpp"

namespace rallies::detect {

std::vector<std::string> baselineNames() {
  return {"median", "particle", "eros-hough", "alberico"};
}

std::unique_ptr<BaselineTracker> makeBaseline(const std::string& name, const SensorGeometry& sensor,
                                              const BaselineConfigs& configs) {
  if (name == "median") return std::make_unique<MedianFilterTracker>(sensor, configs.median);
  if (name == "particle") return std::make_unique<ParticleFilterTracker>(sensor, configs.particle);
  if (name == "eros-hough") return std::make_unique<ErosHoughTracker>(sensor, configs.eros_hough);
  if (name == "alberico") return std::make_unique<AlbericoTracker>(sensor, configs.alberico);
  throw Error("unknown baseline '" + name + "' (median, particle, eros-hough, alberico)");
}

}  // namespace rallies::detect
