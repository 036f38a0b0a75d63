#pragma once
// A short lab A recording of a few event cameras, written into a given folder (a TempDir), for the
// tests of the modules that read recordings.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::test_support {

/// Writes `<parent>/rally_00000` and returns its path.
inline std::filesystem::path writeShortRecording(const std::filesystem::path& parent,
                                                 const std::string& preset, std::uint64_t seed,
                                                 const std::vector<std::string>& cameras,
                                                 double seconds) {
  namespace fs = std::filesystem;
  const fs::path dir = parent / "rally_00000";
  sim::RecordingConfig rc;
  rc.rig = loadRig(fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml");
  rc.preset_name = preset;
  rc.preset =
      sim::loadPreset(fs::path(RALLIES_SOURCE_DIR) / "configs/presets" / (preset + ".yaml"));
  rc.seed = seed;
  rc.event_cameras = cameras;
  rc.max_duration_s = seconds;
  rc.version = "test";
  sim::writeRecording(rc, dir);
  return dir;
}

}  // namespace rallies::test_support
