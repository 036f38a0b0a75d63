#pragma once
// Binary event crops: 64 x 64 pixel windows of an event camera around the ball, a pixel being 1
// when at least one event (either polarity) fell on it during a time window, with the ball centre
// in crop pixels. The format of the real set `tuebingen-event-crops` (Ziegler et al.,
// cogsys-tuebingen/snn-edge-benchmark):
//
// - `crops.bin`: frames one after another, 512 bytes each: 64 rows of 64 pixels, row-major,
//   8 pixels per byte, most significant bit first. Pixel (row r, column c) of frame i is bit
//   7 - (c % 8) of byte i * 512 + r * 8 + c / 8.
// - `gt.csv`: header `index,x,y`, then one line per frame, `i,x,y`: the ball centre in crop
//   pixels, x along the columns and y along the rows; the centre of pixel (c, r) is at (c, r).
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::io {

inline constexpr int kCropSizePx = 64;
inline constexpr std::size_t kCropPixels = std::size_t(kCropSizePx) * kCropSizePx;
inline constexpr std::size_t kCropBytes = kCropPixels / 8;  ///< one packed frame

struct EventCrop {
  std::array<std::uint8_t, kCropPixels> active{};  ///< 0 or 1, index row * 64 + column
  Vec2 centre_px = Vec2::Zero();                   ///< ball centre (x = column, y = row)

  [[nodiscard]] bool at(int column, int row) const {
    return active[std::size_t(row) * kCropSizePx + std::size_t(column)] != 0;
  }
  void set(int column, int row, bool on = true) {
    active[std::size_t(row) * kCropSizePx + std::size_t(column)] = on ? 1 : 0;
  }
  [[nodiscard]] int count() const;
  /// The mean (column, row) of the active pixels, in the labels' convention; none when empty.
  [[nodiscard]] std::optional<Vec2> centroid() const;
};

/// One frame from its 512 packed bytes, and back (any non-zero pixel packs as 1).
void unpackCrop(const std::uint8_t* bytes, EventCrop& crop);
void packCrop(const EventCrop& crop, std::uint8_t* bytes);

/// Reads `dir/crops.bin` and `dir/gt.csv`. Throws Error naming the file (and the line for
/// gt.csv) on a missing file, a crops.bin that is not a whole number of frames, a malformed
/// line, an index out of order, a non-finite centre, or frame and label counts that differ.
std::vector<EventCrop> readEventCrops(const std::filesystem::path& dir);

/// Writes `dir/crops.bin` and `dir/gt.csv` (creates `dir`); throws Error if it cannot.
void writeEventCrops(const std::filesystem::path& dir, const std::vector<EventCrop>& crops);

}  // namespace rallies::io
