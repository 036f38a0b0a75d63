#pragma once
// One front for every event file rallies reads: RAW (EVT 2.0, 2.1, 3.0), DAT and HDF5, chosen by
// content and extension; and for the two it writes (EVT 3.0 RAW, HDF5). Files are decoded in
// chunks of about one buffer (1 MiB by default), never loaded whole.
//
// Times are absolute: the camera's counter as recorded, unwrapped into 64 bits; nothing is ever
// subtracted from them (Prophesee's tools shift times to start near zero by default, which
// breaks multi-camera alignment).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "rallies/core/event.hpp"
#include "rallies/io/event_decoding.hpp"
#include "rallies/io/raw_header.hpp"

namespace rallies::io {

struct ReadOptions {
  /// Skip and count bad words/events/trailing bytes instead of throwing an Error.
  bool skip_invalid = false;
  /// false: the unchecked fast path, for trusted files.
  bool validate = true;
  /// Sensor size for files that do not give one (old RAW and DAT headers).
  std::optional<SensorGeometry> geometry;
  /// Forces the EVT 2.1 byte order (legacy = halves swapped). Without it, the header's
  /// `endianness` option, else the order the data show (EventFileInfo::byte_order_from_data).
  std::optional<bool> evt21_legacy;
  /// Bytes read from the file at a time.
  std::size_t buffer_bytes = std::size_t{1} << 20;
};

struct EventFileInfo {
  std::filesystem::path path;
  EventFormat format = EventFormat::Evt3;
  SensorGeometry geometry;
  Metadata metadata;               ///< camera metadata: header keys or HDF5 string attributes
  bool legacy_byte_order = false;  ///< EVT 2.1 only
  /// EVT 2.1: the header gives no byte order and none was asked for, so it was read from the
  /// data (evt21::guessLegacyByteOrder; normal when the data do not tell).
  bool byte_order_from_data = false;
  TimeUs time_base_us = 0;        ///< RAW `time_base_us` key, added to every time
  std::uint64_t data_offset = 0;  ///< RAW, DAT: first byte after the header
  std::uint64_t file_bytes = 0;
  /// The camera the metadata names (`camera_name`: the simulator's and rallies convert's files),
  /// empty where none.
  [[nodiscard]] std::string cameraName() const {
    for (const auto& [key, value] : metadata)
      if (key == "camera_name") return value;
    return {};
  }
};

/// A file opened for reading, chunk by chunk.
class EventReader {
 public:
  virtual ~EventReader() = default;
  [[nodiscard]] const EventFileInfo& info() const { return info_; }
  /// Replaces `chunk` with the next events and triggers. Returns false, with `chunk` empty,
  /// once the file is exhausted.
  virtual bool next(EventChunk& chunk) = 0;
  /// Counters of what was read so far.
  [[nodiscard]] virtual const DecodeStats& stats() const = 0;
  /// How much of the file has been read, from 0 to 1 (RAW, DAT: its bytes; HDF5: its events),
  /// for progress reports.
  [[nodiscard]] virtual double fractionRead() const = 0;

 protected:
  explicit EventReader(EventFileInfo info) : info_(std::move(info)) {}
  EventFileInfo info_;
};

/// The format of `file`: HDF5 by its signature, DAT by its extension, RAW by its header.
/// Throws Error if it is none of them.
EventFormat detectEventFormat(const std::filesystem::path& file);

/// Opens `file` for reading. Throws Error on a missing or bad header, an unsupported format, or
/// no known sensor geometry.
std::unique_ptr<EventReader> openEventFile(const std::filesystem::path& file,
                                           const ReadOptions& options = {});

/// Calls `fn` with each chunk of `file`; returns the counters.
DecodeStats forEachEventChunk(const std::filesystem::path& file, const ReadOptions& options,
                              const std::function<void(const EventChunk&)>& fn);

/// Reads the whole file at once (small files, tests).
EventChunk readEventFile(const std::filesystem::path& file, const ReadOptions& options = {},
                         DecodeStats* stats = nullptr);

/// Events and triggers with t0 <= t < t1. HDF5 reads only that range, through its index; RAW
/// and DAT files are decoded from the start up to t1.
EventChunk readEventTimeRange(const std::filesystem::path& file, TimeUs t0, TimeUs t1,
                              const ReadOptions& options = {}, DecodeStats* stats = nullptr);

/// A file opened for writing (EVT 3.0 RAW or HDF5).
class EventWriter {
 public:
  virtual ~EventWriter() = default;
  /// Appends events and triggers, each time-sorted; the EVT 3.0 writer also needs the two
  /// streams together in time order (triggers are held until a later event arrives).
  virtual void write(std::span<const Event> events, std::span<const TriggerEvent> triggers) = 0;
  virtual void close() = 0;
  [[nodiscard]] virtual EventFormat format() const = 0;
};

/// The format written for `file`'s extension: .raw -> EVT 3.0, .hdf5/.h5 -> HDF5.
EventFormat writerFormatFor(const std::filesystem::path& file);
/// The same without the error: none for an extension that names no output format.
std::optional<EventFormat> writerFormatByName(const std::filesystem::path& file);

/// Creates `file` in `format` (Evt2, Evt21, Evt3 or Hdf5), carrying `metadata` (camera keys)
/// over; `evt21_legacy`: EVT 2.1 in the IMX636 legacy byte order (halves swapped).
std::unique_ptr<EventWriter> createEventWriter(const std::filesystem::path& file,
                                               EventFormat format, SensorGeometry geometry,
                                               const Metadata& metadata = {},
                                               bool evt21_legacy = false);

/// What a conversion read and wrote.
struct ConvertSummary {
  EventFileInfo input;
  EventFormat output_format = EventFormat::Evt3;
  DecodeStats stats;  ///< of the input
  std::uint64_t events_written = 0;
  std::uint64_t triggers_written = 0;
  std::optional<TimeUs> t_first_us, t_last_us;  ///< over events and triggers
};

/// Streams `in` into `out` (EVT 3.0 or HDF5), carrying the camera metadata over. The output is
/// written to "OUT.part" and renamed when complete, so a failure leaves no partial file. Throws
/// Error on bad input (unless skipped with `options.skip_invalid`) or when `in` and `out` are
/// the same file.
ConvertSummary convertEventFile(const std::filesystem::path& in, const std::filesystem::path& out,
                                EventFormat out_format, const ReadOptions& options = {},
                                bool out_evt21_legacy = false);

}  // namespace rallies::io
