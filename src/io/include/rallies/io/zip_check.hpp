#pragma once
// Integrity check of ZIP archives (the container of LibTorch model and optimiser files): every
// entry's data against the CRC-32 its central directory stores. LibTorch's reader does not check
// them, so a flipped byte in a weight would load silently.
#include <cstdint>
#include <filesystem>

namespace rallies::io {

struct ZipCheck {
  std::uint64_t entries = 0;  ///< entries checked
  std::uint64_t bytes = 0;    ///< uncompressed bytes checked
  /// A fingerprint of the contents: FNV-1a over every entry's name, without its first path
  /// component, and CRC-32, in name order. A LibTorch archive names its top folder after its
  /// file, so the same model saved under another name keeps its fingerprint.
  std::uint64_t content_id = 0;
};

/// Checks every entry of the archive `file` (stored or deflated; ZIP64 records understood).
/// Throws Error naming the file and the entry on a damaged, truncated or unreadable archive.
ZipCheck checkZipArchive(const std::filesystem::path& file);

}  // namespace rallies::io
