#pragma once
// Frame files in HDF5: the raw Bayer frames of one frame camera (docs/formats.md, "Frame files").
//   /frames      uint16 [N, H, W], extendible, chunks of 32 x 256 pixels of a frame, shuffle +
//   deflate /trigger_us  int64 [N], strictly increasing: each frame's trigger time on the rig's
//   clock root attributes  width, height, bit_depth (int32), bayer_pattern, camera_name (strings),
//                    exposure_us (float64)
// The writer appends a frame at a time; the reader reads frames by index or by trigger time
// without loading the file. The HDF5 library stays out of this header.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::io {

/// Chunks of /frames: tiles of one frame, this many rows and columns.
inline constexpr int kFrameChunkRows = 32;
inline constexpr int kFrameChunkCols = 256;

/// What a frame file says about its camera.
struct FrameFileInfo {
  int width_px = 0;
  int height_px = 0;
  int bit_depth = 12;                  ///< 1 to 16; values are below 2^bit_depth
  std::string bayer_pattern = "RGGB";  ///< RGGB, BGGR, GRBG or GBRG
  std::string camera_name;
  double exposure_us = 0.0;
};

struct Hdf5FrameWriterOptions {
  int deflate_level = 1;  ///< 0 (no deflate) to 9
  bool shuffle = true;    ///< byte shuffle before deflate
};

class Hdf5FrameWriter {
 public:
  /// Creates (truncates) `file`. Throws Error for a bad info (size, bit depth, pattern) or if the
  /// file cannot be created.
  Hdf5FrameWriter(const std::filesystem::path& file, FrameFileInfo info,
                  Hdf5FrameWriterOptions options = {});
  Hdf5FrameWriter(const Hdf5FrameWriter&) = delete;
  Hdf5FrameWriter& operator=(const Hdf5FrameWriter&) = delete;
  /// Closes the file if close() was not called (errors are then lost).
  ~Hdf5FrameWriter();

  /// Appends one frame (width x height values, row-major). Throws Error when its size is wrong,
  /// a value does not fit the bit depth, or the trigger time is not after the previous one.
  void write(TimeUs trigger_us, std::span<const std::uint16_t> frame);
  /// Closes the file.
  void close();

  [[nodiscard]] std::uint64_t framesWritten() const;
  [[nodiscard]] const FrameFileInfo& info() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class Hdf5FrameReader {
 public:
  /// Opens `file`; throws Error naming the file and the problem when it is not a frame file
  /// (missing dataset or attribute, wrong rank, shape or type, triggers not increasing).
  explicit Hdf5FrameReader(const std::filesystem::path& file);
  Hdf5FrameReader(const Hdf5FrameReader&) = delete;
  Hdf5FrameReader& operator=(const Hdf5FrameReader&) = delete;
  ~Hdf5FrameReader();

  [[nodiscard]] const std::filesystem::path& path() const;
  [[nodiscard]] const FrameFileInfo& info() const;
  [[nodiscard]] std::uint64_t frameCount() const;
  /// All trigger times (read when the file is opened).
  [[nodiscard]] const std::vector<TimeUs>& triggerTimes() const;

  /// Frame `index` (width x height values). Throws Error when out of range.
  [[nodiscard]] std::vector<std::uint16_t> readFrame(std::uint64_t index) const;
  /// Into `out` (exactly width x height values).
  void readFrame(std::uint64_t index, std::span<std::uint16_t> out) const;
  /// The region [x0, x1) x [y0, y1) of frame `index` into the same pixels of `out` (a whole
  /// width x height buffer); the other pixels are left as they are. Only the chunks holding the
  /// region are decompressed.
  void readRegion(std::uint64_t index, int x0, int y0, int x1, int y1,
                  std::span<std::uint16_t> out) const;

  /// The frame triggered exactly at `trigger_us`, if any.
  [[nodiscard]] std::optional<std::uint64_t> findFrame(TimeUs trigger_us) const;
  /// The first frame triggered at or after `t_us` (frameCount() if none).
  [[nodiscard]] std::uint64_t lowerBound(TimeUs t_us) const;
  /// The frame triggered exactly at `trigger_us`; throws Error when there is none.
  [[nodiscard]] std::vector<std::uint16_t> readFrameAt(TimeUs trigger_us) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rallies::io
