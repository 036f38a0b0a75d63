#pragma once
// A picture of real crops next to simulated ones: two rows of tiles (real above, simulated
// below), each crop scaled up, active pixels light on dark, the disc of the ball centre in red and
// the crop centre (the previous label) as a blue cross, with the active-pixel count under each.
#include <filesystem>
#include <vector>

#include "rallies/eval/crop_stats.hpp"
#include "rallies/io/event_crops.hpp"

namespace rallies::eval {

struct CropFigureOptions {
  int scale = 4;                ///< screen pixels per crop pixel
  double disc_radius_px = 8.0;  ///< drawn around the ball centre
  Vec2 crop_centre_px{31.0, 31.0};
};

/// Writes the PNG; throws Error if it cannot. Either row may be empty.
void writeCropFigure(const std::vector<io::EventCrop>& real, const std::vector<io::EventCrop>& sim,
                     const std::filesystem::path& file, const CropFigureOptions& options = {});

/// The mean shapes of two sets side by side (AlignedMean: motion to the right, the ball's disc
/// in red), and below them the profile along the motion line through the centre (the mean of
/// the rows |across| <= 1) of both, real in black and simulated in red. Throws Error if the
/// means differ in size or the file cannot be written.
void writeAlignedFigure(const AlignedMean& real, const AlignedMean& sim,
                        const std::filesystem::path& file, const CropFigureOptions& options = {});

}  // namespace rallies::eval
