#pragma once
// The detector's inputs and training samples.
//
// An input is a crop of a window's event surface, [channels][height][width] float32:
//   - 2 channels (OFF, ON): surface of active events with the decay of repr::SurfaceConfig
//     (linear by default, tau = window length), the paper's representation;
//   - 1 channel: binary occupancy (any event of either polarity in the window), the
//     representation of the real crops `tuebingen-event-crops`.
// A crop may be transformed about its centre (zoom, flips), the augmentations of training:
// events and ball targets go through the same map, so that the position, the radius (times the
// zoom) and the velocity (times the zoom, negated along a flipped axis) stay consistent.
//
// Training samples of labelled recordings (RecordingSamples): windows ending at label times, as
// crops around the ball translated at random so that it is not always centred; negative crops
// centred on a random event of the window away from the ball (players, rackets, the net); and
// windows whose label is not visible (ball out of the image or behind the table or net).
// A label marked visible whose disc holds fewer than `min_support_events` events of the window
// (the ball hidden by a player, which a recording's labels cannot know) is ambiguous and is
// never drawn.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/detect/detection.hpp"
#include "rallies/repr/surface.hpp"

namespace rallies::detect {

struct InputSpec {
  int channels = 2;  ///< 2: polarity surface, 1: binary occupancy
  int width_px = 64;
  int height_px = 64;
  TimeUs window_us = 5000;
  repr::Decay decay = repr::Decay::Linear;
  [[nodiscard]] std::size_t size() const {
    return std::size_t(channels) * std::size_t(width_px) * std::size_t(height_px);
  }
  friend bool operator==(const InputSpec&, const InputSpec&) = default;
};

/// Zoom and flips about the crop's centre c = (x0 + (width - 1) / 2, y0 + (height - 1) / 2):
/// a sensor pixel index p maps to crop indices ((p - c) * zoom * flip + c - origin). Flips are
/// exact on pixels (x' = width - 1 - x); a zoom rounds each event to the nearest crop pixel.
struct CropTransform {
  double zoom = 1.0;
  bool flip_x = false;
  bool flip_y = false;
};

/// The crop with top-left sensor pixel (x0, y0), of the window of `events` ending at `t_ref_us`
/// (events before t_ref - window and after t_ref are ignored), into `out` (spec.size() floats).
void renderCrop(std::span<const Event> events, TimeUs t_ref_us, const InputSpec& spec, int x0,
                int y0, const CropTransform& transform, std::span<float> out);

/// The first pixel, along one axis, of a crop of `crop_px` centred at `centre_px`, kept inside a
/// sensor of `sensor_px` (0 when the crop is larger than the sensor).
int cropOrigin(double centre_px, int crop_px, int sensor_px);

/// A ball in sensor coordinates mapped into the crop (position, radius and velocity), the
/// position in the convention `pixels` (the same in and out: renderCrop maps the events' pixel
/// indices, so a target in the projected convention is shifted into the index one for the map
/// and back).
BallTarget transformTarget(const BallTarget& ball, const InputSpec& spec, int x0, int y0,
                           const CropTransform& transform,
                           PixelConvention pixels = PixelConvention::Projected);

/// One training sample: an input and the balls in it (crop coordinates).
struct TrainingSample {
  std::vector<float> input;
  std::vector<BallTarget> balls;
};

/// Anything that draws training samples.
class SampleSource {
 public:
  virtual ~SampleSource() = default;
  [[nodiscard]] virtual const InputSpec& spec() const = 0;
  /// A fresh sample drawn with `rng` (deterministic given the generator's state).
  virtual TrainingSample draw(std::mt19937_64& rng) = 0;
};

/// Which labels a recording's samples use.
enum class LabelSource : std::uint8_t {
  Pipeline,  ///< labels/labels.h5, written by `rallies label` (the pseudo ground truth)
  Truth,     ///< truth.h5, the simulator's exact projection (evaluation only)
};

struct Augmentation {
  double p_zoom = 0.1;
  double zoom_min = 0.75, zoom_max = 1.33;
  double p_flip_x = 0.1;
  double p_flip_y = 0.1;
  /// Probability of exchanging the OFF and ON channels of a 2-channel crop (a ball darker than
  /// its background instead of brighter). 0, the default, draws nothing from the generator, so
  /// trainings without it are unchanged.
  double p_swap_polarity = 0.0;
  /// Probability of removing the ball's events on one side of a line through it from a crop
  /// with a visible ball (the label kept): a half of the ball that gives no events, as a shaded
  /// half against a background about as bright might. The line's direction is drawn uniformly,
  /// its offset from the ball's centre uniformly within +-`drop_half_offset` radii, and a share
  /// of up to `drop_half_keep_max` of the removed side's events survives. Each event is taken
  /// relative to the ball's centre at its own time, back along the label's velocity, and only
  /// events within the radius plus 1.5 px of it count as the ball's. 0, the default, draws
  /// nothing from the generator, so trainings without it are unchanged.
  double p_drop_half = 0.0;
  double drop_half_offset = 0.3;
  double drop_half_keep_max = 0.25;
};

/// The events of `window` (ending at `t_ref_us`) without those of `ball` on the far side of the
/// line through c + offset_r * r * (cos a, sin a) perpendicular to that direction, where c is
/// the ball's centre at each event's time (Augmentation::p_drop_half), each removed event kept
/// with probability `keep` (drawn from `rng` only when keep > 0). Event positions are pixel
/// centres (x + 0.5, y + 0.5), the recording labels' convention.
std::vector<Event> dropBallHalf(std::span<const Event> window, TimeUs t_ref_us,
                                const BallTarget& ball, double angle_rad, double offset_r,
                                double keep, std::mt19937_64& rng);

struct RecordingSampleConfig {
  InputSpec spec;
  LabelSource labels = LabelSource::Pipeline;
  double p_negative = 0.2;  ///< crops centred on a random event away from the ball
  /// The ball's centre stays this far inside the crop when it is translated.
  double border_px = 6.0;
  int min_support_events = 5;  ///< events in 1.5 r + 1 px of a visible label
  Augmentation augmentation;
  /// Label times used (every n-th 1 kHz label).
  int label_stride = 1;
  /// The labels' pixel convention for the augmentations' mirrors and zooms. Recording labels are
  /// Projected; Index reproduces the training of the shipped surface model (`rallies train
  /// --legacy-flip-labels`).
  PixelConvention label_pixels = PixelConvention::Projected;
};

/// One event camera of a recording, held in memory: events and labels at 1 kHz.
struct CameraData {
  std::string recording;
  std::string camera;
  int width_px = 0, height_px = 0;
  std::vector<Event> events;
  struct Label {
    TimeUs t_us = 0;
    BallTarget ball;
    bool visible = false;
  };
  std::vector<Label> labels;
  /// The window of events ending at t (t - window, t].
  [[nodiscard]] std::span<const Event> window(TimeUs t_us, TimeUs window_us) const;
};

/// Reads every event camera of a recording with its labels (pipeline labels need
/// labels/labels.h5: an Error says to run `rallies label` first). Truth visibility: in the
/// image and less than half the silhouette hidden.
std::vector<CameraData> loadRecordingCameras(const std::filesystem::path& recording_dir,
                                             LabelSource labels,
                                             const std::vector<std::string>& only_cameras = {});

/// Samples of labelled recordings.
class RecordingSamples final : public SampleSource {
 public:
  RecordingSamples(std::vector<CameraData> cameras, RecordingSampleConfig config);
  [[nodiscard]] const InputSpec& spec() const override { return config_.spec; }
  TrainingSample draw(std::mt19937_64& rng) override;
  /// Usable (camera, label) pairs: positives and not-visible windows.
  [[nodiscard]] std::size_t positives() const { return positives_.size(); }
  [[nodiscard]] std::size_t absent() const { return absent_.size(); }

 private:
  struct Ref {
    std::uint32_t camera, label;
  };
  TrainingSample make(const Ref& ref, bool negative, std::mt19937_64& rng) const;
  std::vector<CameraData> cameras_;
  RecordingSampleConfig config_;
  std::vector<Ref> positives_;
  std::vector<Ref> absent_;
};

/// Samples of ready-made inputs with one ball each (simulated crops of the real set's
/// representation): a random whole-pixel translation of up to `max_shift_px` per axis (zero
/// fill), flips with the augmentation's probabilities; with probability `p_empty` an empty
/// input without a ball.
class ImageSamples final : public SampleSource {
 public:
  struct Item {
    std::vector<float> input;
    BallTarget ball;
  };
  ImageSamples(InputSpec spec, std::vector<Item> items, int max_shift_px = 8,
               Augmentation augmentation = {}, double p_empty = 0.05);
  [[nodiscard]] const InputSpec& spec() const override { return spec_; }
  TrainingSample draw(std::mt19937_64& rng) override;

 private:
  InputSpec spec_;
  std::vector<Item> items_;
  int max_shift_px_;
  Augmentation aug_;
  double p_empty_;
};

/// Events of `events` within `radius_px` of (x, y).
int eventsNear(std::span<const Event> events, double x_px, double y_px, double radius_px);

}  // namespace rallies::detect
