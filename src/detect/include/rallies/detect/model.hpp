#pragma once
// The YOLOv4-tiny-style ball network (docs/detector.md), its inference and its training.
// LibTorch stays inside this module's sources: this header names no torch type.
//
// Structure at width multiplier w (channel counts times w, at least 4): conv 32 s2, conv 64 s2,
// three CSPDarknet53-tiny blocks (3x3 conv; the second half of its channels through two 3x3
// convs, concatenated and fused by a 1x1 conv; concatenated with the block's input conv) with a
// 2x2 max-pool after the first two, so the third runs at stride 16; neck conv 512 3x3, 256 1x1,
// 512 3x3 and the stride-16 head; from the 256 1x1 conv: 128 1x1, upsample x2, concatenation
// with the second block's fused features, conv 256 3x3 and the stride-8 head. Batch norm and
// leaky ReLU (0.1) everywhere except the heads' 1x1 output convs (linear, with bias; objectness
// bias initialised at logit(0.01)).
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "rallies/detect/heads.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/io/zip_check.hpp"

namespace rallies::detect {

struct ModelConfig {
  double width = 0.25;  ///< 1.0: the paper's full width
  int in_channels = 2;
  HeadLayout heads;
  InputSpec input;  ///< the representation the model was trained on (crop size for training)
};

/// Number of convolution weights and biases.
std::int64_t parameterCount(const ModelConfig& config);

/// Who runs the network's forward pass: LibTorch, or OpenCV's DNN module on the same weights
/// converted to a Darknet description in memory (docs/detector.md, "Backends").
enum class Backend : std::uint8_t { LibTorch, OpenCv };
const char* toString(Backend backend);
/// "libtorch" or "opencv"; throws Error otherwise.
Backend parseBackend(const std::string& name);

/// Inference. Not thread-safe; one per thread.
class Detector {
 public:
  /// A model with fresh weights (seeded).
  Detector(const ModelConfig& config, std::uint64_t seed);
  /// Loads a model written by save() or by training; throws Error naming the file.
  explicit Detector(const std::filesystem::path& model_file);
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;

  [[nodiscard]] const ModelConfig& config() const;
  /// The archive check of the file it was loaded from (entries, fingerprint); all zero for a
  /// model with fresh weights or an average.
  [[nodiscard]] const io::ZipCheck& archiveCheck() const;
  void save(const std::filesystem::path& model_file) const;

  /// The mean of several models' weights and batch-norm statistics (weight averaging, as in
  /// stochastic weight averaging and "model soups"): meant for models of one training, e.g. the
  /// last stages of a fine-tuning. The models must share the network and the input (width,
  /// channels, heads, representation); throws Error naming the file that differs. The result
  /// takes the first model's description.
  static Detector average(std::span<const std::filesystem::path> model_files);

  /// The backend of forward() and detect() from now on (default LibTorch). Switching to OpenCV
  /// converts the current weights (changed weights need a new switch).
  void setBackend(Backend backend);
  [[nodiscard]] Backend backend() const;
  /// Writes the network as a Darknet pair (cfg text, weights binary) that OpenCV's DNN module
  /// and Darknet-format tools read: convolutional (batch norm, leaky 0.1), route (with groups for
  /// the CSP split), maxpool, upsample; the two heads are linear 1x1 convolutions, the network's
  /// unconnected outputs. No [yolo] layers: decoding stays ours.
  void exportDarknet(const std::filesystem::path& cfg_file,
                     const std::filesystem::path& weights_file) const;

  /// Raw head outputs for a batch of inputs [batch][channels][height][width] (height and width
  /// multiples of the largest stride); per head [batch][anchors * 6][rows][cols].
  std::array<std::vector<float>, kHeads> forward(std::span<const float> batch, int batch_size,
                                                 int height, int width);

  /// Flip averaging (off by default): detect() also runs each input mirrored left-right,
  /// top-bottom and both (one batch four times as large), and averages every answer of the
  /// plain input with the nearest answer of each mirrored one (within its radius, at least 2 px)
  /// after undoing the mirror: position, radius, velocity and confidence. A ball that all four
  /// find then gets, in a mirrored crop, the mirror of its answer, and biases that turn with a
  /// mirror cancel (docs/detector.md). Four times the inference.
  void setFlipAveraging(bool on);
  [[nodiscard]] bool flipAveraging() const;

  /// Detections (after suppression) in each input of the batch, at confidence >= threshold,
  /// offset by each input's origin (sensor px) and stamped with its time.
  struct Input {
    std::span<const float> data;
    int x0_px = 0, y0_px = 0;
    TimeUs t_us = 0;
  };
  std::vector<std::vector<Detection>> detect(std::span<const Input> inputs, int height, int width,
                                             double threshold = 0.1, double nms_iou = 0.3);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  friend struct TrainAccess;
};

/// Sets the number of threads LibTorch uses (intra-op); returns the previous value.
int setTorchThreads(int threads);
/// Sets the number of threads OpenCV uses (the OpenCV backend); returns the previous value.
int setOpenCvThreads(int threads);

/// A loss weight interpolated linearly from `start` to `end` over steps [from, to].
struct WeightSchedule {
  double start = 1.0, end = 1.0;
  std::int64_t from_step = 0, to_step = 0;
  [[nodiscard]] double at(std::int64_t step) const;
};

struct TrainConfig {
  std::int64_t steps = 4000;  ///< optimiser steps
  int batch = 12;
  int accumulation = 2;  ///< batches per optimiser step
  double lr = 1e-4;
  double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  double weight_decay = 0.01;
  /// Objectness and position first, velocity later (the paper's curriculum).
  WeightSchedule w_objectness{1.0, 1.0, 0, 0};
  WeightSchedule w_position{5.0, 5.0, 0, 0};
  WeightSchedule w_radius{0.5, 2.0, 0, 2000};
  WeightSchedule w_velocity{0.0, 2.0, 500, 3000};
  std::uint64_t seed = 1;
  int threads = 2;
  std::filesystem::path checkpoint;  ///< written every `checkpoint_every` steps and at the end
  std::int64_t checkpoint_every = 250;
  bool resume = false;  ///< continue from `checkpoint` when it exists
  /// Fine-tuning: start from this model's weights (the same network: width, channels, heads)
  /// with a fresh optimiser at step 0; ignored when a checkpoint is resumed. Empty: initial
  /// weights from the seed.
  std::filesystem::path init;
  /// When set and it turns true (a signal handler's flag), the training stops after the step in
  /// progress, writes its checkpoint there and returns with `interrupted`: a --resume goes on
  /// from it as if nothing had happened.
  const std::atomic<bool>* stop = nullptr;
};

struct LossTerms {
  double total = 0, objectness = 0, position = 0, radius = 0, velocity = 0;
};

struct TrainProgress {
  std::int64_t step = 0, steps = 0;
  LossTerms loss;  ///< running mean over the last steps
  double elapsed_s = 0, eta_s = 0;
};

struct TrainResult {
  std::int64_t steps = 0;       ///< steps done in total (resumed ones included)
  std::int64_t first_step = 0;  ///< where this run started (0, or a resumed checkpoint's step)
  double wall_s = 0;
  LossTerms first_loss, last_loss;  ///< means over the first and last `loss_steps` of this run
  std::int64_t loss_steps = 0;      ///< steps in each of those means (10, fewer in a short run)
  bool interrupted = false;         ///< stopped by `TrainConfig::stop` before `config.steps`
};

/// Trains `model` on `source` (whose spec must match the model's input). Deterministic given the
/// seed and thread count. `progress` is called after every step.
TrainResult train(Detector& model, SampleSource& source, const TrainConfig& config,
                  const std::function<void(const TrainProgress&)>& progress = {});

}  // namespace rallies::detect
