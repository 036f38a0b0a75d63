#pragma once
// Surfaces of active events, the detector's input: two channels (OFF, ON), each pixel holding a
// decayed copy of the latest timestamp T of its polarity in the window ending at t_ref:
//   linear:       value = max(0, 1 - (t_ref - T) / tau)
//   exponential:  value = exp(-(t_ref - T) / tau)
// and 0 where the window holds no event of that polarity (tau defaults to the window length,
// 5 ms). Layout: channel-major [2][height][width] (channel 0 = OFF, 1 = ON), float32 or IEEE
// half (FP16, half the transfer). Building a window's surface touches only the pixels of its
// events: the builder clears the pixels the previous window set instead of the whole array.
// Also: crops (optionally downsampled) built without the full surface, and binary occupancy
// (any event in the last tau, no polarity) for the real event crops.
#include <cstdint>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"

namespace rallies::repr {

enum class Decay : std::uint8_t { Linear, Exponential };

struct SurfaceConfig {
  int width_px = 1280;
  int height_px = 720;
  double tau_us = 5000.0;
  Decay decay = Decay::Linear;
};

/// The decayed value of a timestamp `age_us` = t_ref - T old: 1 at age 0, 0 for a negative age
/// (an event after t_ref) and, with linear decay, from age tau on.
float decayValue(double age_us, const SurfaceConfig& config);

/// IEEE 754 binary16 from float (round to nearest even), and back.
std::uint16_t toHalf(float f);
float fromHalf(std::uint16_t h);

/// A reusable full-sensor surface (float32 or FP16).
class SurfaceBuilder {
 public:
  explicit SurfaceBuilder(SurfaceConfig config, bool fp16 = false);

  /// Builds the surface of `events` at `t_ref_us`. The events must be in time order (as an
  /// EventWindow gives them): each one's value replaces its pixel's. Events after t_ref, and with
  /// linear decay those tau or more before it, leave their pixel at 0. An event outside the
  /// sensor is an Error.
  void build(std::span<const Event> events, TimeUs t_ref_us);

  [[nodiscard]] const SurfaceConfig& config() const { return config_; }
  [[nodiscard]] bool fp16() const { return fp16_; }
  /// float32 data ([2][H][W]); empty when fp16.
  [[nodiscard]] std::span<const float> data() const { return f32_; }
  /// FP16 data ([2][H][W]); empty when float32.
  [[nodiscard]] std::span<const std::uint16_t> dataHalf() const { return f16_; }
  /// Value at (channel, x, y) as float, whichever the storage.
  [[nodiscard]] float at(int channel, int x, int y) const;
  /// Pixels set by the last build (channel-major indices).
  [[nodiscard]] std::size_t touched() const { return touched_.size(); }

 private:
  SurfaceConfig config_;
  bool fp16_;
  std::vector<float> f32_;
  std::vector<std::uint16_t> f16_;
  std::vector<std::uint32_t> touched_;
};

/// A crop [x0, x0 + width * factor) x [y0, y0 + height * factor) of the surface, downsampled by
/// `factor` (each output pixel takes the latest timestamp over its factor x factor block), as
/// float32 [2][height][width]. Only events inside the crop are looked at.
std::vector<float> surfaceCrop(std::span<const Event> events, TimeUs t_ref_us,
                               const SurfaceConfig& config, int x0, int y0, int width, int height,
                               int factor = 1);

/// Binary occupancy over [x0, x0 + width) x [y0, y0 + height): 1 where any event (either
/// polarity) fell in (t_ref - tau, t_ref], row-major.
std::vector<std::uint8_t> occupancy(std::span<const Event> events, TimeUs t_ref_us, TimeUs tau_us,
                                    int x0, int y0, int width, int height);

}  // namespace rallies::repr
