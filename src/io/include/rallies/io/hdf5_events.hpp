#pragma once
// Event files in HDF5, in Prophesee's layout (docs/formats.md):
//   /CD/events          {x: uint16, y: uint16, p: int16, t: int64}, chunked (16384 events),
//                       shuffle + deflate (standard filters, not Prophesee's ECF codec)
//   /CD/indexes         {id: uint64, ts: int64}: entry k has ts = T0 + 2000 k (T0 the first event
//                       time rounded down to a multiple of 2000 us) and id = the first event at
//                       or after ts; attribute `offset` = 0 (times are stored unshifted)
//   /EXT_TRIGGER/events {p: int16, t: int64, id: int16}
//   root attributes     version, geometry ("WxH"), format, and camera metadata as strings
// The writer appends in streaming fashion; the reader reads ranges of events, and time ranges
// through the index without reading the whole file. The HDF5 library stays out of this header.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/io/event_decoding.hpp"
#include "rallies/io/raw_header.hpp"

namespace rallies::io {

/// Period of /CD/indexes entries.
inline constexpr TimeUs kHdf5IndexPeriodUs = 2000;

struct Hdf5WriterOptions {
  int deflate_level = 1;             ///< 0 (no deflate) to 9
  bool shuffle = true;               ///< byte shuffle before deflate
  std::size_t chunk_events = 16384;  ///< chunk size of /CD/events
};

class Hdf5EventWriter {
 public:
  /// Creates (truncates) `file`. Throws Error if it cannot be created.
  Hdf5EventWriter(const std::filesystem::path& file, SensorGeometry geometry,
                  const Metadata& metadata = {}, Hdf5WriterOptions options = {});
  Hdf5EventWriter(const Hdf5EventWriter&) = delete;
  Hdf5EventWriter& operator=(const Hdf5EventWriter&) = delete;
  /// Closes the file if close() was not called (errors are then lost).
  ~Hdf5EventWriter();

  /// Appends events; they must be time-sorted (also across calls), at t >= 0, on the sensor,
  /// with polarity 0 or 1 (Error otherwise).
  void write(std::span<const Event> events);
  /// Appends triggers; they must be time-sorted, at t >= 0, with value 0 or 1 and id >= 0.
  void writeTriggers(std::span<const TriggerEvent> triggers);
  /// Writes what is buffered and closes the file.
  void close();

  [[nodiscard]] std::uint64_t eventsWritten() const;
  [[nodiscard]] std::uint64_t triggersWritten() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class Hdf5EventReader {
 public:
  /// Opens `file`; throws Error if it is not an HDF5 event file, or if /CD/events uses a filter
  /// this HDF5 library lacks (Prophesee's ECF).
  explicit Hdf5EventReader(const std::filesystem::path& file);
  Hdf5EventReader(const Hdf5EventReader&) = delete;
  Hdf5EventReader& operator=(const Hdf5EventReader&) = delete;
  ~Hdf5EventReader();

  [[nodiscard]] const std::filesystem::path& path() const;
  /// From the `geometry` attribute; {0, 0} when absent.
  [[nodiscard]] SensorGeometry geometry() const;
  /// Root string attributes other than version, geometry and format.
  [[nodiscard]] const Metadata& metadata() const;
  [[nodiscard]] std::uint64_t eventCount() const;
  [[nodiscard]] std::uint64_t triggerCount() const;
  [[nodiscard]] bool hasIndex() const;

  /// Appends events [first, first + count) (clamped to the file) to `out`.
  void readEvents(std::uint64_t first, std::uint64_t count, std::vector<Event>& out) const;
  /// Appends triggers [first, first + count) (clamped) to `out`.
  void readTriggers(std::uint64_t first, std::uint64_t count, std::vector<TriggerEvent>& out) const;
  /// Time of event `i`.
  [[nodiscard]] TimeUs eventTime(std::uint64_t i) const;

  /// The first event with time >= t (eventCount() if none). Uses /CD/indexes to narrow the
  /// search to one index period, checks the index against the events, and falls back to a
  /// bisection over the events when there is no usable index.
  [[nodiscard]] std::uint64_t lowerBoundEvents(TimeUs t) const;
  /// The first trigger at or after `from` with time >= t (triggerCount() if none), by
  /// bisection.
  [[nodiscard]] std::uint64_t lowerBoundTriggers(TimeUs t, std::uint64_t from = 0) const;

  /// Events and triggers with t0 <= t < t1.
  [[nodiscard]] EventChunk readTimeRange(TimeUs t0, TimeUs t1) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// HDF5 objects open in this process: files and what is open in them (datasets, groups, named
/// types, attributes), and dataspaces; not property lists or transient types, which the library
/// keeps its own of. 0 once every reader and writer is gone, also after errors (tests check that
/// no such handle leaks).
[[nodiscard]] std::int64_t openHdf5Objects();

}  // namespace rallies::io
