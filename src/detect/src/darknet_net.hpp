#pragma once
// Internal to the detect module: the ball network run by OpenCV's DNN module from a Darknet
// description (cfg text and weights bytes, written by Detector::exportDarknet). Keeps OpenCV's
// headers out of the torch translation unit and out of every public header.
#include <array>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "rallies/detect/heads.hpp"

namespace rallies::detect::internal {

class DarknetNet {
 public:
  /// Throws Error when OpenCV cannot read the description.
  DarknetNet(const std::string& cfg, const std::vector<char>& weights, int in_channels);
  ~DarknetNet();
  DarknetNet(const DarknetNet&) = delete;
  DarknetNet& operator=(const DarknetNet&) = delete;

  /// Raw head outputs, as Detector::forward: {stride 8, stride 16}, each [batch][12][rows][cols].
  std::array<std::vector<float>, kHeads> forward(std::span<const float> batch, int batch_size,
                                                 int height, int width);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sets OpenCV's thread count; returns the previous one.
int setOpenCvThreads(int threads);

}  // namespace rallies::detect::internal
