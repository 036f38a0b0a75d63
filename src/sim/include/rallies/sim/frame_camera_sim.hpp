#pragma once
// Frame (APS) cameras of the simulated lab: one triggered exposure of a Bayer sensor.
//
// A frame integrates the scene over its exposure window [t, t + exposure]. The static room is the
// renderer's cached background; only the 16 x 16 pixel tiles that moving things (ball, players,
// rackets) touch during the exposure are rendered, at sub-exposure samples spaced so that each
// primitive's image moves at most `max_blur_px_per_sample` between two samples, and averaged
// (motion blur). The linear RGB is then sampled through the colour filter array (the camera's
// Bayer pattern), turned into digital numbers (gain, black level), given shot and read noise,
// optionally gamma-encoded, and quantised to 8 or 12 bits (stored as uint16). Lens distortion is
// the renderer's: its rays are unprojected through the camera's distortion.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rallies/sim/render.hpp"

namespace rallies::sim {

/// Tone curve from the sensor's linear signal to the stored value.
enum class FrameTransfer : std::uint8_t {
  Linear,  ///< raw sensor values (machine-vision default)
  Gamma,   ///< x^(1 / gamma) on the signal above the black level, normalised to the range
};

struct FrameCameraSimOptions {
  /// Exposure time; 0: the camera's `exposure_us` (an Error if that is 0 too).
  double exposure_us = 0.0;
  /// Sub-exposure samples: each primitive gets enough that its image moves at most this far
  /// between two samples (counted in powers of two), within [min_samples, max_samples].
  double max_blur_px_per_sample = 1.0;
  int min_samples = 1;
  int max_samples = 32;
  /// Signal above the black level, in DN, for linear intensity I at the camera's exposure:
  /// gain * I * (full scale - black level) * (exposure / camera exposure). Gain 1: a white
  /// surface under the full light (I = 1) just reaches full scale.
  double gain = 1.0;
  /// Electrons at full scale with gain 1 (sets the shot noise). 10500 e- is the full well of a
  /// 1440 x 1080 machine-vision sensor (Sony IMX273 class).
  double full_well_e = 10500.0;
  /// Shot noise: Gaussian with the variance of the Poisson electron count, in DN.
  bool shot_noise = true;
  /// Read noise sigma in DN of the output bit depth (about 2.5 e- at 12 bits and gain 1).
  double read_noise_dn = 1.0;
  /// 8 or 12.
  int bit_depth = 12;
  /// Black level (offset) in DN; negative: 1/64 of full scale (64 at 12 bits, 4 at 8 bits).
  double black_level_dn = -1.0;
  FrameTransfer transfer = FrameTransfer::Linear;
  double gamma = 2.2;  ///< for FrameTransfer::Gamma
  /// Colour filter array; empty: the camera's `bayer_pattern` (RGGB when that is empty too).
  std::string bayer_pattern;
};

/// How one frame was rendered.
struct FrameRenderStats {
  int max_samples_used = 0;           ///< samples of the most blurred tiles
  std::uint64_t rendered_pixels = 0;  ///< pixel renders over all samples
  std::uint64_t tiles = 0;            ///< 16 x 16 tiles rendered (at least once)
};

/// Channel (0 R, 1 G, 2 B) of each site of the 2 x 2 Bayer cell, indexed by 2 (y & 1) + (x & 1).
/// Accepts RGGB, BGGR, GRBG, GBRG; throws Error for anything else.
std::array<int, 4> bayerChannels(const std::string& pattern);

/// The black level and full-scale value (DN) the options give.
double blackLevelDn(const FrameCameraSimOptions& options);
double fullScaleDn(const FrameCameraSimOptions& options);
/// The exposure the options give for a camera (us); throws Error when it is not positive.
double exposureUs(const CameraModel& camera, const FrameCameraSimOptions& options);

/// One frame triggered at `t_trigger_s` (rally time, seconds): width x height values, row-major,
/// in [0, 2^bit_depth - 1]. Deterministic in `seed` (draw one per frame, e.g. from the camera and
/// the trigger index). Throws Error for bad options.
std::vector<std::uint16_t> renderBayerFrame(const CameraRenderer& renderer,
                                            const DynamicScene& scene, double t_trigger_s,
                                            const FrameCameraSimOptions& options,
                                            std::uint64_t seed, FrameRenderStats* stats = nullptr);

/// The noise-free linear RGB the sensor integrates over the exposure (3 floats per pixel,
/// row-major): the image the Bayer frame is sampled from.
std::vector<float> renderExposureRgb(const CameraRenderer& renderer, const DynamicScene& scene,
                                     double t_trigger_s, const FrameCameraSimOptions& options,
                                     FrameRenderStats* stats = nullptr);

/// Bilinear demosaicing for viewing and tests: each missing channel is the mean of the 3 x 3
/// neighbours that carry it. Values map linearly from [black_level_dn, 2^bit_depth - 1] to
/// [0, 255]. Returns 3 bytes per pixel, row-major.
std::vector<std::uint8_t> debayerBilinear(std::span<const std::uint16_t> raw, int width_px,
                                          int height_px, const std::string& bayer_pattern,
                                          int bit_depth, double black_level_dn = 0.0);

}  // namespace rallies::sim
