#pragma once
// Statistics of binary event crops (io::EventCrop), computed the same way on real and simulated
// crops so that the two can be compared:
//
// - active pixels: pixels with at least one event in the window;
// - share inside the disc: active pixels whose centre lies within `disc_radius_px` of the ball
//   centre, over all active pixels;
// - share inside the best-placed disc: the same for the disc of that radius, moved by up to
//   `best_disc_search_px` (steps of 0.5 px) from the ball centre to where it holds the most active
//   pixels; insensitive to a bias or noise of the labels;
// - trailing length: how far active pixels reach behind the ball along its motion, beyond the
//   disc. Pixels inside a corridor of half-width disc_radius_px + corridor_margin_px around the
//   motion line through the centre count; their distance behind the centre, s = -(p - c) . d, is
//   ranked and the `trail_rank`-th largest (a few stray noise pixels do not move it) minus the
//   disc radius is the trailing length (0 when it does not pass the disc);
// - leading reach: the same ahead of the centre, s = (p - c) . d, minus the disc radius, and not
//   clamped: negative when the active pixels stop short of the disc's front, positive when they
//   reach beyond it (a label lagging behind the ball, or a larger ball);
// - front share: of the active pixels within disc_radius_px + corridor_margin_px of the centre,
//   the share ahead of it (s > 0): 0.5 for a symmetric ring, more for a leading crescent;
// - best-placed disc shift along the motion: (best-placed disc centre - c) . d;
// - centre offset: distance of the ball centre from the crop centre.
//
// The motion direction d: the crops are centred on the ball's previous label, so the ball moved
// from the crop centre to its centre: d = (c - crop centre) / |c - crop centre| when the offset is
// at least `min_offset_px`. Otherwise (the first label of a recording, a ball at rest) d is the
// principal axis of the active pixels near the ball, oriented so that their centroid lies behind.
#include <cstddef>
#include <optional>
#include <vector>

#include "rallies/io/event_crops.hpp"

namespace rallies::eval {

enum class MotionSource : unsigned char {
  CentreOffset,   ///< from the label's offset to the crop centre (the previous label)
  PrincipalAxis,  ///< from the shape of the active pixels
  Given,          ///< passed in by the caller
  None,           ///< too few pixels to tell
};
const char* toString(MotionSource source);

struct CropStatsOptions {
  double disc_radius_px = 8.0;
  double corridor_margin_px = 1.0;
  int trail_rank = 3;
  double min_offset_px = 1.0;
  Vec2 crop_centre_px{31.0, 31.0};  ///< where the previous label lies (the real set's convention)
  double best_disc_search_px = 4.0;
  double axis_radius_px = 32.0;  ///< pixels this close to the centre define the principal axis
};

struct CropStats {
  int active_px = 0;
  std::optional<double> inside_share;  ///< none without active pixels
  std::optional<double> best_disc_share;
  Vec2 best_disc_shift_px = Vec2::Zero();    ///< best-placed disc centre minus the ball centre
  std::optional<double> trail_px;            ///< none without a direction or corridor pixels
  std::optional<double> lead_px;             ///< none without a direction or corridor pixels
  std::optional<double> front_share;         ///< none without a direction or pixels near the centre
  std::optional<double> best_disc_along_px;  ///< none without a direction or active pixels
  double offset_px = 0;
  MotionSource motion = MotionSource::None;
  Vec2 direction = Vec2::Zero();  ///< unit motion direction in crop pixels (x column, y row)
};

/// Statistics of one crop with the motion direction estimated as described above.
CropStats cropStats(const io::EventCrop& crop, const CropStatsOptions& options = {});
/// Same with a known motion direction (need not be unit; zero means unknown).
CropStats cropStats(const io::EventCrop& crop, const Vec2& direction,
                    const CropStatsOptions& options = {});

/// Quartiles (linear interpolation between order statistics, as numpy's default) and mean.
struct Quantiles {
  std::size_t n = 0;
  double q25 = 0, median = 0, q75 = 0, mean = 0;
};
Quantiles quantiles(std::vector<double> values);

struct SetSummary {
  std::size_t crops = 0;
  std::size_t empty_crops = 0;        ///< without any active pixel
  std::size_t principal_axis = 0;     ///< crops whose direction came from the principal axis
  std::size_t without_direction = 0;  ///< crops without a trailing length
  Quantiles active_px, inside_share, best_disc_share, trail_px, offset_px, lead_px, front_share,
      best_disc_along_px;
};
SetSummary summarise(const std::vector<CropStats>& stats);

/// The mean shape of a set of crops in the frame of each one's motion: cell (i, j) is the share
/// of crops whose pixel nearest to c + a d + b n is active, where c is the crop's ball centre,
/// d its motion direction (CropStats::direction), n = (-d.y, d.x), a = j - half_px (ahead
/// positive) and b = i - half_px. Points outside a crop count as inactive. Crops without a
/// direction are left out (`crops` counts the others).
struct AlignedMean {
  int half_px = 0;
  std::size_t crops = 0;
  std::vector<double> share;  ///< (2 half_px + 1)^2, row-major: row i (across), column j (along)
  double at(int along, int across) const {
    return share[std::size_t((across + half_px) * (2 * half_px + 1) + (along + half_px))];
  }
};
/// `stats[k]` must be cropStats of `crops[k]`; throws Error if the sizes differ or half_px < 1.
AlignedMean alignedMean(const std::vector<io::EventCrop>& crops,
                        const std::vector<CropStats>& stats, int half_px = 20);
/// Mean absolute difference of two aligned means over their cells (0: the same mean shape);
/// throws Error if their sizes differ.
double alignedDistance(const AlignedMean& a, const AlignedMean& b);

}  // namespace rallies::eval
