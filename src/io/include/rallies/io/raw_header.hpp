#pragma once
// The text header of Prophesee RAW (and DAT) files: lines "% key value", ended by "% end" or by
// the first line that does not start with "% ". The `format` key (e.g.
// "EVT3;height=720;width=1280", "EVT21;height=720;width=1280;endianness=legacy") names the
// encoding and is authoritative; older files only have `evt 2.0|2.1|3.0` and `geometry WxH`.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rallies/core/event.hpp"

namespace rallies::io {

/// The encodings rallies reads (all) and writes (EVT 3.0 and HDF5).
enum class EventFormat {
  Evt2,   ///< RAW, EVT 2.0: 32-bit words
  Evt21,  ///< RAW, EVT 2.1: 64-bit vectorised words
  Evt3,   ///< RAW, EVT 3.0: 16-bit stateful words
  Dat,    ///< DAT: 8-byte CD records
  Hdf5,   ///< HDF5 in Prophesee's layout
};

/// "EVT 2.0", "EVT 2.1", "EVT 3.0", "DAT", "HDF5".
std::string_view formatName(EventFormat format);

/// Key/value pairs, in order (header lines, HDF5 string attributes).
using Metadata = std::vector<std::pair<std::string, std::string>>;

struct RawHeader {
  Metadata entries;              ///< every "% key value" line before the end, in file order
  std::uint64_t size_bytes = 0;  ///< header length: the binary data starts at this byte
  bool has_end = false;          ///< whether it ended with "% end"

  /// The value of the first entry with `key`, or nullptr.
  [[nodiscard]] const std::string* find(std::string_view key) const;
};

/// Parses the header at the start of `bytes` (the beginning of a file; `at_eof` says whether
/// that is the whole file). Throws Error naming `source` if a header line is not terminated
/// within `bytes` and the file goes on.
RawHeader parseRawHeader(std::string_view bytes, bool at_eof, const std::string& source);

/// Reads and parses the header of `file` (at most its first MiB).
RawHeader readRawHeader(const std::filesystem::path& file);

/// What a RAW header says about the binary data.
struct RawFormat {
  EventFormat format = EventFormat::Evt3;
  SensorGeometry geometry;         ///< {0, 0} when the header does not give it
  bool legacy_byte_order = false;  ///< EVT 2.1 with the two 32-bit halves swapped (IMX636)
  bool byte_order_given = false;   ///< whether the `format` value has an `endianness` option
  TimeUs time_base_us = 0;         ///< `time_base_us` key (0 to 2^62): added to every time
};

/// Interprets a RAW header. Throws Error naming `source` when no event format is given, when it
/// is not one of EVT 2.0, 2.1, 3.0, or when a value cannot be parsed.
RawFormat rawFormat(const RawHeader& header, const std::string& source);

/// Header text: "% key value" lines in order, then "% end".
std::string formatRawHeader(const Metadata& entries);

/// The entries that describe the camera and the recording (serial number, date, ...), i.e.
/// all but those describing the encoding (`format`, `evt`, `geometry`, `time_base_us`).
Metadata cameraMetadata(const Metadata& entries);

/// Header entries of an EVT 3.0 file like an EVK4's: `metadata` (the camera keys of a source
/// file) plus `evt 3.0`, `format EVT3;height=H;width=W`, `geometry WxH` and, when non-zero,
/// `time_base_us`, sorted by key.
Metadata evt3HeaderEntries(SensorGeometry geometry, const Metadata& metadata, TimeUs time_base_us);
/// The same for EVT 2.0 (`evt 2.0`, `format EVT2;height=H;width=W`) and EVT 2.1 (`evt 2.1`,
/// `format EVT21;height=H;width=W;endianness=legacy`, the endianness option only for the legacy
/// byte order, as Prophesee's IMX636 plugins write it); `format` is Evt2, Evt21 or Evt3.
Metadata rawHeaderEntries(EventFormat format, SensorGeometry geometry, const Metadata& metadata,
                          TimeUs time_base_us, bool evt21_legacy = false);

/// Parses "1280x720"; returns {0, 0} when `text` is not of that form.
SensorGeometry parseGeometry(std::string_view text);

}  // namespace rallies::io
