#pragma once
// Loading a detector model for a command: its backend and thread counts (cmd_detect.cpp).
#include <CLI/CLI.hpp>
#include <string>

#include "rallies/detect/model.hpp"

namespace rallies::cli {

/// A command's model: loaded from `file`, run by `backend` ("libtorch" or "opencv"; the same
/// weights), with both backends' thread counts set to `threads`, flip averaging if asked.
detect::Detector loadModel(const std::string& file, const std::string& backend, int threads,
                           bool flip_average = false);
/// loadModel for a model of the real crops' representation (1 ms binary occupancy, one channel);
/// Error for any other.
detect::Detector loadRealCropsModel(const std::string& file, const std::string& backend,
                                    int threads, bool flip_average = false);
/// The evaluations' --backend option (default libtorch, the backend of docs/results.md).
void addBackendOption(CLI::App* command, std::string& backend);
/// The --flip-average flag (detect::Detector::setFlipAveraging).
void addFlipAverageOption(CLI::App* command, bool& flip_average);
/// The --threshold option (detection confidence, [0, 1]) with its default shown.
void addThresholdOption(CLI::App* command, double& threshold);
/// The --threads option (1 to 256) with its default shown; `what` is its help text.
void addThreadsOption(CLI::App* command, int& threads,
                      const std::string& what = "Inference threads");

}  // namespace rallies::cli
