#pragma once
// A picture of real crops next to simulated ones: two rows of tiles (real above, simulated
// below), each crop scaled up, active pixels light on dark, the disc of the ball centre in red and
// the crop centre (the previous label) as a blue cross, with the active-pixel count under each.
#include <filesystem>
#include <string>
#include <vector>

#include "rallies/eval/crop_stats.hpp"
#include "rallies/io/event_crops.hpp"
#include "rallies/viz/canvas.hpp"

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

/// A circle drawn on a crop tile (crop pixel-index coordinates, as the labels'); nothing is
/// drawn where `present` is false.
struct CropMark {
  bool present = false;
  Vec2 centre_px = Vec2::Zero();
  double radius_px = 0;
};

/// Crops with a method's answers: tiles in rows of `per_row`, active pixels light on dark, each
/// crop's label (its centre_px) as the ball's disc in red (radius options.disc_radius_px) with a
/// red centre dot, the answer as a green circle of its own radius with a green centre dot, and
/// `captions[i]` under tile i. Throws Error unless answers and captions have one entry per crop
/// and per_row >= 1.
viz::Canvas answerFigure(const std::vector<io::EventCrop>& crops,
                         const std::vector<CropMark>& answers,
                         const std::vector<std::string>& captions, const std::string& title,
                         int per_row = 6, const CropFigureOptions& options = {});

/// Where answerFigure() puts the centre of crop pixel `at_px` of tile `index` (for tests and
/// callers that annotate further).
Vec2 answerFigurePoint(std::size_t index, const Vec2& at_px, int per_row = 6,
                       const CropFigureOptions& options = {});

}  // namespace rallies::eval
